//! The experiment's summary and the paper's Table 1: per condition, the
//! boxes' travelled distance summed over the trials (mean across seeds with
//! a 95 % confidence interval) beside the paper's value, and the pusher's
//! final average reward. Rendered as terminal text ([`render_table`]),
//! Markdown and CSV rows (used by the file writers).

use crate::stats::{MeanCi, mean_ci95};
use crate::{ConditionResult, ExperimentError, Protocol};
use serde::{Deserialize, Serialize};

/// The experiment's results: what summary.json holds.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Summary {
    /// How the runs were made.
    pub protocol: Protocol,
    /// One entry per condition, in the order given to [`summarize`].
    pub conditions: Vec<ConditionSummary>,
}

/// The aggregated results of one condition.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ConditionSummary {
    /// Condition name.
    pub name: String,
    /// Number of runs (seeds) aggregated.
    pub seeds: usize,
    /// Per seed, the boxes' travelled distance summed over all trials (m):
    /// mean across seeds and 95 % CI.
    pub box_distance_m: MeanCi,
    /// Per seed, the pusher's average reward at the end of the run: mean
    /// across seeds and 95 % CI.
    pub pusher_avg_reward_final: MeanCi,
    /// The paper's Table 1 value for this condition, if it has one.
    pub paper_box_distance_m: Option<f64>,
}

/// The paper's six conditions and their Table 1 distances (m), in the order `lida experiment`
/// runs them: random, handcoded, the three constant rates, dynamic.
pub const PAPER_TABLE1: [(&str, f64); 6] = [
    ("random", 0.2338),
    ("handcoded", 1.2023),
    ("constant_0.1", 0.3223),
    ("constant_0.5", 0.9521),
    ("constant_0.9", 0.6357),
    ("dynamic", 1.6002),
];

/// The paper's Table 1 distance (m) for a condition name; `None` for any other name.
pub fn paper_table1_distance(condition: &str) -> Option<f64> {
    PAPER_TABLE1
        .iter()
        .find(|(name, _)| *name == condition)
        .map(|&(_, distance)| distance)
}

/// Aggregates each condition's runs, keeping the order of `conditions`.
///
/// Errors if a condition has no runs, if a run's per-trial vectors do not
/// have `protocol.trials` entries, or if a value is not finite.
pub fn summarize(
    protocol: &Protocol,
    conditions: &[ConditionResult],
) -> Result<Summary, ExperimentError> {
    let trials = protocol.trials as usize;
    let conditions = conditions
        .iter()
        .map(|c| {
            if c.runs.is_empty() {
                return Err(ExperimentError::NoRuns {
                    condition: c.name.clone(),
                });
            }
            for run in &c.runs {
                for (field, len) in [
                    ("trial_box_distance_m", run.trial_box_distance_m.len()),
                    (
                        "trial_box_displacement_m",
                        run.trial_box_displacement_m.len(),
                    ),
                ] {
                    if len != trials {
                        return Err(ExperimentError::TrialCountMismatch {
                            condition: c.name.clone(),
                            seed: run.seed,
                            field,
                            expected: trials,
                            found: len,
                        });
                    }
                }
            }
            let distances: Vec<f64> = c.runs.iter().map(|r| r.total_box_distance_m()).collect();
            let rewards: Vec<f64> = c.runs.iter().map(|r| r.pusher_avg_reward_final()).collect();
            Ok(ConditionSummary {
                name: c.name.clone(),
                seeds: c.runs.len(),
                box_distance_m: mean_ci95(&distances)
                    .map_err(|e| e.context(format!("condition `{}`, box distance", c.name)))?,
                pusher_avg_reward_final: mean_ci95(&rewards).map_err(|e| {
                    e.context(format!("condition `{}`, pusher's final reward", c.name))
                })?,
                paper_box_distance_m: paper_table1_distance(&c.name),
            })
        })
        .collect::<Result<_, _>>()?;
    Ok(Summary {
        protocol: protocol.clone(),
        conditions,
    })
}

/// The one-line description of Table 1's numbers.
fn caption(summary: &Summary) -> String {
    format!(
        "Sum over {} trials of the boxes' travelled distance (m), mean across seeds, \
         95% CI of the mean (Student t, n-1 dof); pusher's final average reward, mean ± 95% CI.",
        summary.protocol.trials
    )
}

/// Mean ± half-width with 4 decimals.
fn plus_minus(m: &MeanCi) -> String {
    format!("{:.4} ± {:.4}", m.mean, m.half_width())
}

/// Table 1 as terminal text with aligned columns, which `lida experiment`
/// prints last.
pub fn render_table(summary: &Summary) -> String {
    let header = [
        "Condition",
        "Seeds",
        "Distance (m)",
        "95% CI (m)",
        "Paper (m)",
        "Pusher reward (final)",
    ];
    let rows: Vec<[String; 6]> = summary
        .conditions
        .iter()
        .map(|c| {
            [
                c.name.clone(),
                c.seeds.to_string(),
                format!("{:.4}", c.box_distance_m.mean),
                format!(
                    "[{:.4}, {:.4}]",
                    c.box_distance_m.ci95[0], c.box_distance_m.ci95[1]
                ),
                c.paper_box_distance_m
                    .map_or_else(|| "-".to_string(), |p| format!("{p:.4}")),
                plus_minus(&c.pusher_avg_reward_final),
            ]
        })
        .collect();
    let mut widths = header.map(|h| h.chars().count());
    for row in &rows {
        for (w, cell) in widths.iter_mut().zip(row) {
            *w = (*w).max(cell.chars().count());
        }
    }
    let line = |cells: &[&str]| -> String {
        let mut out = String::new();
        for (i, (cell, w)) in cells.iter().zip(widths).enumerate() {
            let pad = " ".repeat(w - cell.chars().count());
            if i > 0 {
                out.push_str("  ");
            }
            if i == 0 {
                out.push_str(cell);
                out.push_str(&pad);
            } else {
                out.push_str(&pad);
                out.push_str(cell);
            }
        }
        out.truncate(out.trim_end().len());
        out.push('\n');
        out
    };
    let mut out = format!("Table 1. {}\n", caption(summary));
    out.push_str(&line(&header));
    let total: usize = widths.iter().sum::<usize>() + 2 * (widths.len() - 1);
    out.push_str(&"-".repeat(total));
    out.push('\n');
    for row in &rows {
        let cells: Vec<&str> = row.iter().map(String::as_str).collect();
        out.push_str(&line(&cells));
    }
    out
}

/// Escapes a cell for a Markdown table.
fn md_cell(s: &str) -> String {
    s.replace('|', "\\|")
}

/// Table 1 as a Markdown document (table1.md).
pub(crate) fn render_markdown(summary: &Summary) -> String {
    let p = &summary.protocol;
    let mut out = String::from("# Table 1: box-pushing distance per condition\n\n");
    out.push_str(&caption(summary));
    out.push_str(&format!(
        " World `{}`, {} trials × {} steps per run.\n\n",
        md_cell(&p.world),
        p.trials,
        p.steps_per_trial
    ));
    out.push_str(
        "| Condition | Seeds | Distance (m) | CI95 low (m) | CI95 high (m) | Paper (m) | Pusher avg reward (final) |\n",
    );
    out.push_str("|---|--:|--:|--:|--:|--:|--:|\n");
    for c in &summary.conditions {
        out.push_str(&format!(
            "| {} | {} | {:.4} | {:.4} | {:.4} | {} | {} |\n",
            md_cell(&c.name),
            c.seeds,
            c.box_distance_m.mean,
            c.box_distance_m.ci95[0],
            c.box_distance_m.ci95[1],
            c.paper_box_distance_m
                .map_or_else(String::new, |v| format!("{v:.4}")),
            plus_minus(&c.pusher_avg_reward_final),
        ));
    }
    out
}

/// Header of table1.csv.
pub(crate) const TABLE_CSV_HEADER: [&str; 9] = [
    "condition",
    "seeds",
    "box_distance_mean_m",
    "box_distance_ci95_low_m",
    "box_distance_ci95_high_m",
    "paper_box_distance_m",
    "pusher_avg_reward_final_mean",
    "pusher_avg_reward_final_ci95_low",
    "pusher_avg_reward_final_ci95_high",
];

/// Rows of table1.csv, floats in Rust's round-tripping `{}` format.
pub(crate) fn table_csv_rows(summary: &Summary) -> Vec<[String; 9]> {
    summary
        .conditions
        .iter()
        .map(|c| {
            [
                c.name.clone(),
                c.seeds.to_string(),
                c.box_distance_m.mean.to_string(),
                c.box_distance_m.ci95[0].to_string(),
                c.box_distance_m.ci95[1].to_string(),
                c.paper_box_distance_m
                    .map_or_else(String::new, |v| v.to_string()),
                c.pusher_avg_reward_final.mean.to_string(),
                c.pusher_avg_reward_final.ci95[0].to_string(),
                c.pusher_avg_reward_final.ci95[1].to_string(),
            ]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support;

    #[test]
    fn paper_values() {
        assert_eq!(paper_table1_distance("dynamic"), Some(1.6002));
        assert_eq!(paper_table1_distance("handcoded"), Some(1.2023));
        assert_eq!(paper_table1_distance("constant_0.5"), Some(0.9521));
        assert_eq!(paper_table1_distance("constant_0.9"), Some(0.6357));
        assert_eq!(paper_table1_distance("constant_0.1"), Some(0.3223));
        assert_eq!(paper_table1_distance("random"), Some(0.2338));
        assert_eq!(paper_table1_distance("Dynamic"), None);
        assert_eq!(paper_table1_distance("constant_0.3"), None);
    }

    #[test]
    fn summarize_synthetic_records() {
        let protocol = test_support::protocol();
        let conditions = test_support::conditions();
        let s = summarize(&protocol, &conditions).expect("valid records");
        assert_eq!(s.protocol, protocol);
        assert_eq!(s.conditions.len(), 2);
        let names: Vec<&str> = s.conditions.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names, ["dynamic", "my_condition"]);

        let d = &s.conditions[0];
        assert_eq!(d.seeds, 3);
        assert_eq!(d.paper_box_distance_m, Some(1.6002));
        // Seeds 7, 8, 9: distance = 0.1 + 0.01 s + 0.2 → 0.37, 0.38, 0.39.
        assert!((d.box_distance_m.mean - 0.38).abs() < 1e-12);
        assert_eq!(d.box_distance_m.n, 3);
        // sd 0.01, t(0.975, 2) = 4.302653 → half width 0.0248414.
        assert!((d.box_distance_m.half_width() - 0.024_841_4).abs() < 1e-6);
        // Reward (5 + s) / 20 → 0.6, 0.65, 0.7.
        assert!((d.pusher_avg_reward_final.mean - 0.65).abs() < 1e-12);

        let m = &s.conditions[1];
        assert_eq!(m.paper_box_distance_m, None);
        // Scale 2: distance 2 (0.1 + 0.01 s) + 0.4 → mean 0.76.
        assert!((m.box_distance_m.mean - 0.76).abs() < 1e-12);
    }

    #[test]
    fn summarize_rejects_empty_conditions_and_wrong_trial_counts() {
        let protocol = test_support::protocol();
        let mut conditions = test_support::conditions();
        conditions[1].runs.clear();
        assert!(matches!(
            summarize(&protocol, &conditions),
            Err(ExperimentError::NoRuns { condition }) if condition == "my_condition"
        ));

        let mut conditions = test_support::conditions();
        conditions[0].runs[1].trial_box_displacement_m.push(0.0);
        assert!(matches!(
            summarize(&protocol, &conditions),
            Err(ExperimentError::TrialCountMismatch {
                seed: 8,
                field: "trial_box_displacement_m",
                expected: 2,
                found: 3,
                ..
            })
        ));

        let mut conditions = test_support::conditions();
        conditions[0].runs[0].pusher_reward_sum = f64::NAN;
        let err = summarize(&protocol, &conditions).expect_err("NaN reward");
        assert!(err.to_string().contains("condition `dynamic`"), "{err}");
    }

    #[test]
    fn terminal_table_is_aligned() {
        let s = summarize(&test_support::protocol(), &test_support::conditions())
            .expect("valid records");
        let text = render_table(&s);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 5, "{text}");
        assert!(lines[0].contains("Sum over 2 trials"));
        assert!(lines[1].starts_with("Condition"));
        assert!(lines[3].starts_with("dynamic "));
        assert!(lines[3].contains("1.6002"));
        assert!(lines[4].starts_with("my_condition "));
        // The last column is right-aligned: the data rows end at the same column.
        let width = |l: &str| l.chars().count();
        assert_eq!(width(lines[3]), width(lines[4]));
        assert_eq!(width(lines[2]), width(lines[3]).max(width(lines[1])));
        // The "Distance" column ends at the same column in header and rows.
        let end = |l: &str, pat: &str| l.find(pat).map(|i| l[..i + pat.len()].chars().count());
        assert_eq!(end(lines[1], "Distance (m)"), end(lines[3], "0.3800"));
    }

    #[test]
    fn markdown_has_header_line_and_rows() {
        let s = summarize(&test_support::protocol(), &test_support::conditions())
            .expect("valid records");
        let md = render_markdown(&s);
        assert!(md.contains("Sum over 2 trials of the boxes' travelled distance"));
        let rows: Vec<&str> = md.lines().filter(|l| l.starts_with('|')).collect();
        assert_eq!(rows.len(), 4);
        assert!(
            rows[2].starts_with("| dynamic | 3 | 0.3800 |"),
            "{}",
            rows[2]
        );
        assert!(rows[2].contains("| 1.6002 |"));
        assert!(rows[3].contains("|  | 0.")); // no paper value
    }
}
