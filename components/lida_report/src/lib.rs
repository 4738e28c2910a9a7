//! `lida report DIR`: the statistics, tables and figures of a sweep, from its
//! `DIR/results.sqlite` alone, so a report can be remade at any time (with other pairs, more
//! resamples) without running anything again.
//!
//! - [`db`]: reading the sweep's database.
//! - [`analysis`]: per cell and metric the mean, median and IQM with 95% stratified bootstrap
//!   intervals; probability of improvement and Welch tests with Holm's correction for pairs;
//!   the paper's ordering (bootstrap probability, Kendall's τ). The statistics are
//!   `lida_stats`' (rliable's algorithms).
//! - [`figures`] (drawn by [`chart`]): metric against each axis, learning curves, β per FSM,
//!   Figure 5 with IQM bands, performance profiles; PNG and SVG.
//! - [`markdown`]: `report.md`. `report.json` holds the same numbers for programs.
//! - [`signs`], [`signs_report`]: the sign measures of the errors in `DIR/traces/` (P(same),
//!   r₁, pooled and within an entry, t's drift), `signs.md` and their figures.
//! - [`synthetic`]: a database of any size, for `lida bench --report`.
//! - [`lab`] (figures: [`lab_figures`]): the report of a `lida lab` database (`kind = lab`):
//!   the settings chosen on the tuning seeds and their held-out scores.

pub mod analysis;
pub mod arena;
pub mod chart;
pub mod db;
pub mod figures;
pub mod glossary;
pub mod lab;
pub mod lab_figures;
pub mod markdown;
pub mod provenance;
pub mod signs;
pub mod signs_report;
pub mod synthetic;

pub use analysis::{Analysis, Options};

use std::path::{Path, PathBuf};

/// Why a report could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// The database could not be read.
    #[error("{path}: {source}")]
    Db {
        /// The database.
        path: PathBuf,
        /// SQLite's words.
        source: rusqlite::Error,
    },
    /// The database holds no run.
    #[error("{0}: no runs yet (run `lida sweep` first)")]
    Empty(PathBuf),
    /// A pair names a cell the sweep does not have.
    #[error("no cell labelled `{0}` in the sweep")]
    UnknownCell(String),
    /// A statistic could not be computed.
    #[error("{what} ({metric}): {source}")]
    Stats {
        /// The cell or comparison.
        what: String,
        /// The metric.
        metric: String,
        /// Why.
        source: lida_stats::StatsError,
    },
    /// A figure could not be drawn.
    #[error("{0}: {1}")]
    Figure(PathBuf, String),
    /// A file could not be written.
    #[error("{0}: {1}")]
    Write(PathBuf, std::io::Error),
    /// A lab database (`lida lab`) could not be read, or its task file no longer parses.
    #[error("{0}: {1}")]
    Lab(PathBuf, String),
    /// A trace could not be read, or a line of it is not a trace line (`path:line: why`).
    #[error("{0}: {1}")]
    Trace(PathBuf, String),
}

impl ReportError {
    pub(crate) fn db(path: &Path, source: rusqlite::Error) -> Self {
        Self::Db {
            path: path.to_owned(),
            source,
        }
    }

    pub(crate) fn stats(what: &str, metric: &str, source: lida_stats::StatsError) -> Self {
        Self::Stats {
            what: what.to_owned(),
            metric: metric.to_owned(),
            source,
        }
    }
}

/// What a report wrote.
#[derive(Debug)]
pub struct Report {
    /// The numbers.
    pub analysis: Analysis,
    /// `report.md`.
    pub markdown: PathBuf,
    /// The figures' PNGs.
    pub figures: Vec<PathBuf>,
}

/// Reads `dir/results.sqlite` and writes `dir/report.md`, `dir/report.json` and
/// `dir/figures/`.
pub fn report(dir: &Path, options: &Options) -> Result<Report, ReportError> {
    let db_path = dir.join("results.sqlite");
    let cells = db::read(&db_path)?;
    let provenance =
        rusqlite::Connection::open_with_flags(&db_path, rusqlite::OpenFlags::SQLITE_OPEN_READ_ONLY)
            .and_then(|db| provenance::read(&db))
            .map_err(|e| ReportError::db(&db_path, e))?;
    let analysis = analysis::analyse(&cells, options)?;
    let figures_dir = dir.join("figures");
    std::fs::create_dir_all(&figures_dir)
        .map_err(|e| ReportError::Write(figures_dir.clone(), e))?;
    let marks = provenance::marks(&provenance);
    let figures = figures::draw_all(&cells, &analysis, options, &figures_dir, &marks)?;
    let markdown = dir.join("report.md");
    let text = markdown::render(&provenance, &analysis, &figures, options, dir);
    std::fs::write(&markdown, text).map_err(|e| ReportError::Write(markdown.clone(), e))?;
    let json = dir.join("report.json");
    let numbers = serde_json::to_string_pretty(&analysis).unwrap_or_default();
    std::fs::write(&json, numbers).map_err(|e| ReportError::Write(json.clone(), e))?;
    Ok(Report {
        analysis,
        markdown,
        figures: figures.into_iter().map(|f| f.png).collect(),
    })
}
