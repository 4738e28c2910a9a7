//! Writes the experiment's output files into one directory: Table 1
//! (table1.md, table1.csv), Fig. 5 (figure5.png, figure5.svg), the per-run
//! rows (runs.csv) and the summary (summary.json).
//!
//! Everything is validated and rendered before the first file is written,
//! so bad input leaves no partial outputs behind. Floats in the CSV files
//! use Rust's round-tripping `{}` format, so the same input gives
//! byte-identical files.

use crate::figure::{figure_series, render_svg, write_png};
use crate::table::{Summary, TABLE_CSV_HEADER, render_markdown, summarize, table_csv_rows};
use crate::{ConditionResult, ExperimentError, Protocol, RunRecord};
use std::path::Path;

/// Names of the files [`write_outputs`] writes, in the order it writes them.
pub const OUTPUT_FILES: [&str; 6] = [
    "table1.md",
    "table1.csv",
    "runs.csv",
    "summary.json",
    "figure5.svg",
    "figure5.png",
];

/// The fixed leading columns of runs.csv; `trial_<k>_box_distance_m` for
/// k = 1..=trials follow.
const RUNS_CSV_COLUMNS: [&str; 9] = [
    "condition",
    "seed",
    "total_box_distance_m",
    "box_displacement_m",
    "pusher_avg_reward_final",
    "pusher_reward_sum",
    "steps_run",
    "reward_updates",
    "broadcasts",
];

/// Writes every output file into `dir` (created if missing) and returns the
/// summary.
///
/// Errors (naming the file where one is involved) if the input is
/// inconsistent — see [`summarize`] and [`crate::mean_curve`] — or a file
/// cannot be written.
pub fn write_outputs(
    dir: &Path,
    protocol: &Protocol,
    conditions: &[ConditionResult],
) -> Result<Summary, ExperimentError> {
    let summary = summarize(protocol, conditions)?;
    let series = figure_series(protocol, conditions)?;

    let path = |name: &str| dir.join(name);
    let md = render_markdown(&summary);
    let table_csv = csv_bytes(
        &path("table1.csv"),
        &TABLE_CSV_HEADER.map(String::from),
        table_csv_rows(&summary),
    )?;
    let runs_csv = csv_bytes(
        &path("runs.csv"),
        &runs_header(protocol.trials),
        conditions.iter().flat_map(|c| &c.runs).map(run_row),
    )?;
    let mut json =
        serde_json::to_string_pretty(&summary).map_err(|source| ExperimentError::Json {
            path: path("summary.json"),
            source,
        })?;
    json.push('\n');
    let svg = render_svg(&series, &path("figure5.svg"))?;

    std::fs::create_dir_all(dir).map_err(|source| ExperimentError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    for (name, bytes) in [
        ("table1.md", md.as_bytes()),
        ("table1.csv", &table_csv),
        ("runs.csv", &runs_csv),
        ("summary.json", json.as_bytes()),
        ("figure5.svg", svg.as_bytes()),
    ] {
        let file = path(name);
        std::fs::write(&file, bytes)
            .map_err(|source| ExperimentError::Io { path: file, source })?;
    }
    write_png(&series, &path("figure5.png"))?;
    Ok(summary)
}

/// Header of runs.csv for `trials` trials.
fn runs_header(trials: u32) -> Vec<String> {
    RUNS_CSV_COLUMNS
        .iter()
        .map(|c| (*c).to_string())
        .chain((1..=trials).map(|k| format!("trial_{k}_box_distance_m")))
        .collect()
}

/// One row of runs.csv.
fn run_row(r: &RunRecord) -> Vec<String> {
    [
        r.condition.clone(),
        r.seed.to_string(),
        r.total_box_distance_m().to_string(),
        r.total_box_displacement_m().to_string(),
        r.pusher_avg_reward_final().to_string(),
        r.pusher_reward_sum.to_string(),
        r.steps_run.to_string(),
        r.reward_updates.to_string(),
        r.broadcasts.to_string(),
    ]
    .into_iter()
    .chain(r.trial_box_distance_m.iter().map(f64::to_string))
    .collect()
}

/// A CSV document in memory; `path` only names the file in errors.
fn csv_bytes<R, I>(path: &Path, header: &[String], rows: I) -> Result<Vec<u8>, ExperimentError>
where
    R: AsRef<[String]>,
    I: IntoIterator<Item = R>,
{
    let err = |source| ExperimentError::Csv {
        path: path.to_path_buf(),
        source,
    };
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header).map_err(err)?;
    for row in rows {
        w.write_record(row.as_ref()).map_err(err)?;
    }
    w.into_inner().map_err(|e| ExperimentError::Io {
        path: path.to_path_buf(),
        source: e.into_error(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support;

    #[test]
    fn runs_header_has_one_column_per_trial() {
        let h = runs_header(3);
        assert_eq!(h.len(), 12);
        assert_eq!(h[0], "condition");
        assert_eq!(h[9], "trial_1_box_distance_m");
        assert_eq!(h[11], "trial_3_box_distance_m");
    }

    #[test]
    fn run_row_uses_round_tripping_floats() {
        let r = test_support::run("dynamic", 7, 1.0);
        let row = run_row(&r);
        assert_eq!(row.len(), 11);
        assert_eq!(row[0], "dynamic");
        assert_eq!(row[1], "7");
        let parsed: f64 = row[2].parse().expect("a float");
        assert_eq!(parsed, r.total_box_distance_m());
        assert_eq!(row[9], r.trial_box_distance_m[0].to_string());
    }

    #[test]
    fn bad_input_writes_nothing() {
        let dir = tempfile::tempdir().expect("tempdir");
        let out = dir.path().join("out");
        let mut conditions = test_support::conditions();
        conditions[1].runs[0].pusher_reward_curve.push(0.0);
        let err = write_outputs(&out, &test_support::protocol(), &conditions)
            .expect_err("curve lengths differ");
        assert!(
            matches!(err, ExperimentError::CurveLengthMismatch { .. }),
            "{err}"
        );
        assert!(!out.exists());
    }
}
