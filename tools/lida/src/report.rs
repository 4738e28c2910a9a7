//! `lida report DIR`: the statistics, tables and figures of a sweep's `DIR/results.sqlite`
//! (`lida_report`), written to `DIR/report.md`, `DIR/report.json` and `DIR/figures/`; and,
//! where `DIR/traces/<group>/*.jsonl` exist, the sign measures of their errors in
//! `DIR/signs.md`, `DIR/signs.json` and `DIR/figures/signs_*`.

use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;

/// Arguments of `lida report`.
#[derive(Args, Debug)]
pub struct ReportArgs {
    /// The sweep's output directory (holds results.sqlite).
    dir: PathBuf,
    /// Bootstrap resamples of every interval.
    #[arg(long, default_value_t = 10_000)]
    resamples: usize,
    /// Seed of the bootstrap streams.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// A pair of cell labels to compare, `X,Y` (repeatable; default: `dynamic` against every
    /// other cell, or the first cell if none is called `dynamic`).
    #[arg(long = "pair", value_parser = parse_pair)]
    pairs: Vec<(String, String)>,
}

fn parse_pair(text: &str) -> Result<(String, String), String> {
    let (x, y) = text
        .split_once(',')
        .ok_or_else(|| format!("`{text}` is not X,Y"))?;
    Ok((x.trim().to_owned(), y.trim().to_owned()))
}

/// Runs `lida report`.
pub fn run(args: ReportArgs) -> Result<()> {
    let traces = args.dir.join("traces");
    if traces.is_dir() {
        signs(&args)?;
        if !args.dir.join("results.sqlite").exists() {
            return Ok(());
        }
    }
    crate::input::check_results(&args.dir)?;
    let options = lida_report::Options {
        resamples: args.resamples,
        seed: args.seed,
        pairs: args.pairs,
    };
    let started = std::time::Instant::now();
    // A `lida lab` database (its `sweep` table says `kind = lab`) has a report of its own.
    let db = args.dir.join("results.sqlite");
    let lab = if db.exists() {
        lida_report::lab::read(&db)?
    } else {
        None
    };
    if let Some(runs) = lab {
        let (analysis, markdown, figures) = lida_report::lab::report(&args.dir, &runs, &options)
            .with_context(|| format!("reporting {}", args.dir.display()))?;
        println!(
            "lab `{}`: {} rows × {} conditions: wrote {} and {} figures in {:.2} s",
            analysis.name,
            analysis.rows.len(),
            analysis.conditions.len(),
            markdown.display(),
            figures.len(),
            started.elapsed().as_secs_f64()
        );
        return Ok(());
    }
    let report = lida_report::report(&args.dir, &options)
        .with_context(|| format!("reporting {}", args.dir.display()))?;
    let runs: usize = report.analysis.cells.iter().map(|c| c.runs).sum();
    println!(
        "{} cells, {runs} runs: wrote {} and {} figures in {:.2} s",
        report.analysis.cells.len(),
        report.markdown.display(),
        report.figures.len(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

/// The sign measures of `DIR/traces/`.
fn signs(args: &ReportArgs) -> Result<()> {
    let options = lida_report::Options {
        resamples: args.resamples,
        seed: args.seed,
        pairs: Vec::new(),
    };
    let report = lida_report::signs_report::report(&args.dir, &options)
        .with_context(|| format!("sign measures of {}", args.dir.join("traces").display()))?;
    println!(
        "{} groups of traces: wrote {} and {} figures",
        report.groups.len(),
        report.markdown.display(),
        report.figures.len()
    );
    Ok(())
}
