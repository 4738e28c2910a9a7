//! The numbers of a report: per cell and metric the mean, median and IQM with their 95%
//! stratified bootstrap intervals; for chosen pairs the probability of improvement with its
//! interval and Welch's test, Holm-corrected over the pairs; for the paper's protocol the
//! bootstrap probability of the paper's ordering and Kendall's τ against its ranking.

use crate::ReportError;
use crate::db::{Cell, METRICS};
use lida_stats::{
    Bootstrap, Estimate, OrderingProbability, Sample, Statistic, WelchTest, holm_bonferroni,
    interval_estimates, kendall_tau_b, ordering_probability, probability_of_improvement_ci,
    welch_t_test,
};
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;

/// How the report computes.
#[derive(Clone, Debug)]
pub struct Options {
    /// Bootstrap resamples of every interval (default 10,000).
    pub resamples: usize,
    /// Seed of the bootstrap streams.
    pub seed: u64,
    /// Pairs (x, y) of cell labels to compare on the first metric; none: the cell labelled
    /// `dynamic` (else the first) against every other.
    pub pairs: Vec<(String, String)>,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            resamples: 10_000,
            seed: 0,
            pairs: Vec::new(),
        }
    }
}

/// Mean, median and IQM of one metric of one cell.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// Mean over runs.
    pub mean: Estimate,
    /// Median over runs.
    pub median: Estimate,
    /// Interquartile mean over runs.
    pub iqm: Estimate,
}

/// One cell's statistics.
#[derive(Clone, Debug, Serialize)]
pub struct CellStats {
    /// Its label.
    pub label: String,
    /// Runs it has.
    pub runs: usize,
    /// Per metric.
    pub metrics: BTreeMap<String, Summary>,
    /// Per FSM: each run's mean β (the mean over its trials of the trial's mean β), their mean
    /// with its interval across runs. FSMs that never learned are absent.
    pub beta: BTreeMap<String, Estimate>,
    /// Free-run launches: per component, the steps it missed (mean over runs, interval).
    /// Empty for runs without them.
    pub missed: BTreeMap<String, Estimate>,
    /// A graph of several attention codelets: per codelet, its share of the broadcasts that
    /// cued reward updates. Empty (and left out of the JSON) for the paper's one codelet.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub codelets: BTreeMap<String, CodeletShare>,
}

/// One codelet's part in a cell's learning.
#[derive(Clone, Debug, Serialize)]
pub struct CodeletShare {
    /// The reward updates its broadcasts cued, summed over the cell's runs.
    pub updates: u64,
    /// Its share of the cued updates: each run's share, their mean over runs with its
    /// interval.
    pub share: Estimate,
}

/// A comparison of two cells on one metric.
#[derive(Clone, Debug, Serialize)]
pub struct PairStats {
    /// The first cell (the one P(X > Y) is about).
    pub x: String,
    /// The second.
    pub y: String,
    /// The metric.
    pub metric: String,
    /// P(X > Y) with its interval.
    pub improvement: Estimate,
    /// Welch's t-test of the means.
    pub welch: WelchTest,
    /// Its p value, Holm-corrected over every pair of the report.
    pub holm_p: f64,
}

/// The paper's claim tested on our runs.
#[derive(Clone, Debug, Serialize)]
pub struct PaperStats {
    /// The six conditions in the paper's order (best first), with our mean box distance and
    /// the paper's Table 1 value.
    pub conditions: Vec<(String, f64, f64)>,
    /// How often bootstrap means come out in exactly the paper's order.
    pub ordering: OrderingProbability,
    /// Kendall's τ-b between our means and the paper's values.
    pub kendall_tau: f64,
}

/// Everything the report computed.
#[derive(Clone, Debug, Serialize)]
pub struct Analysis {
    /// Per cell.
    pub cells: Vec<CellStats>,
    /// The compared pairs.
    pub pairs: Vec<PairStats>,
    /// The paper's ordering, when the six paper conditions are cells.
    pub paper: Option<PaperStats>,
}

/// The runs' values of `metric` in `cell`, as a one-task sample.
pub fn sample(cell: &Cell, metric: &str) -> Result<Sample, ReportError> {
    let runs = cell.runs.iter().map(|r| r.metrics[metric]).collect();
    Sample::from_runs(runs).map_err(|e| ReportError::stats(&cell.label, metric, e))
}

/// Computes the analysis of `cells` (those with runs).
pub fn analyse(cells: &[Cell], options: &Options) -> Result<Analysis, ReportError> {
    let config = Bootstrap {
        resamples: options.resamples,
        ..Bootstrap::seeded(options.seed)
    };
    let cells: Vec<&Cell> = cells.iter().filter(|c| !c.runs.is_empty()).collect();
    // Cells in parallel: each bootstrap has its own seeded stream, so the order of work
    // changes nothing.
    let stats = cells
        .par_iter()
        .map(|cell| cell_stats(cell, &config))
        .collect::<Result<Vec<_>, _>>()?;
    let pairs = compare(&cells, &pairs_of(&cells, options)?, &config)?;
    let paper = paper(&cells, &config)?;
    Ok(Analysis {
        cells: stats,
        pairs,
        paper,
    })
}

fn cell_stats(cell: &Cell, config: &Bootstrap) -> Result<CellStats, ReportError> {
    let mut metrics = BTreeMap::new();
    for metric in METRICS {
        let all = [Statistic::Mean, Statistic::Median, Statistic::Iqm];
        let e = interval_estimates(&sample(cell, metric)?, &all, config)
            .map_err(|e| ReportError::stats(&cell.label, metric, e))?;
        let summary = Summary {
            mean: e[0],
            median: e[1],
            iqm: e[2],
        };
        metrics.insert(metric.to_owned(), summary);
    }
    Ok(CellStats {
        label: cell.label.clone(),
        runs: cell.runs.len(),
        metrics,
        beta: beta_stats(cell, config)?,
        missed: missed_stats(cell, config)?,
        codelets: codelet_stats(cell, config)?,
    })
}

/// Per codelet, the updates its broadcasts cued and its share of each run's (runs without
/// any cued update have no share).
fn codelet_stats(
    cell: &Cell,
    config: &Bootstrap,
) -> Result<BTreeMap<String, CodeletShare>, ReportError> {
    let codelets: std::collections::BTreeSet<&String> = cell
        .runs
        .iter()
        .flat_map(|r| r.codelet_updates.keys())
        .collect();
    let mut out = BTreeMap::new();
    for c in codelets {
        let mut updates = 0;
        let mut shares = Vec::new();
        for run in &cell.runs {
            let total: u64 = run.codelet_updates.values().sum();
            let mine = run.codelet_updates.get(c).copied().unwrap_or(0);
            updates += mine;
            if total > 0 {
                shares.push(mine as f64 / total as f64);
            }
        }
        let what = format!("the share of codelet {c}");
        let sample =
            Sample::from_runs(shares).map_err(|e| ReportError::stats(&cell.label, &what, e))?;
        let e = interval_estimates(&sample, &[Statistic::Mean], config)
            .map_err(|e| ReportError::stats(&cell.label, &what, e))?;
        out.insert(
            c.clone(),
            CodeletShare {
                updates,
                share: e[0],
            },
        );
    }
    Ok(out)
}

/// Per component, the mean over runs of the steps it missed, with its interval.
fn missed_stats(
    cell: &Cell,
    config: &Bootstrap,
) -> Result<BTreeMap<String, Estimate>, ReportError> {
    let components: std::collections::BTreeSet<&String> =
        cell.runs.iter().flat_map(|r| r.missed.keys()).collect();
    let mut out = BTreeMap::new();
    for c in components {
        let per_run: Vec<f64> = cell
            .runs
            .iter()
            .filter_map(|r| r.missed.get(c).copied())
            .collect();
        let what = format!("steps missed by {c}");
        let sample =
            Sample::from_runs(per_run).map_err(|e| ReportError::stats(&cell.label, &what, e))?;
        let e = interval_estimates(&sample, &[Statistic::Mean], config)
            .map_err(|e| ReportError::stats(&cell.label, &what, e))?;
        out.insert(c.clone(), e[0]);
    }
    Ok(out)
}

/// Per FSM, the mean over runs of each run's mean β, with its interval.
fn beta_stats(cell: &Cell, config: &Bootstrap) -> Result<BTreeMap<String, Estimate>, ReportError> {
    let fsms: std::collections::BTreeSet<&String> = cell
        .runs
        .iter()
        .flat_map(|r| r.trial_beta.iter().flat_map(|t| t.keys()))
        .collect();
    let mut out = BTreeMap::new();
    for fsm in fsms {
        let per_run: Vec<f64> = cell
            .runs
            .iter()
            .filter_map(|r| {
                let b: Vec<f64> = r
                    .trial_beta
                    .iter()
                    .filter_map(|t| t.get(fsm).copied())
                    .collect();
                (!b.is_empty()).then(|| b.iter().sum::<f64>() / b.len() as f64)
            })
            .filter(|b| b.is_finite())
            .collect();
        let Ok(sample) = Sample::from_runs(per_run) else {
            continue;
        };
        let e = interval_estimates(&sample, &[Statistic::Mean], config)
            .map_err(|e| ReportError::stats(&cell.label, &format!("mean β of {fsm}"), e))?;
        out.insert(fsm.clone(), e[0]);
    }
    Ok(out)
}

/// The pairs to compare: the options', or the `dynamic` (else first) cell against the others.
fn pairs_of(cells: &[&Cell], options: &Options) -> Result<Vec<(usize, usize)>, ReportError> {
    let index = |label: &str| {
        cells
            .iter()
            .position(|c| c.label == label)
            .ok_or_else(|| ReportError::UnknownCell(label.to_owned()))
    };
    if !options.pairs.is_empty() {
        return options
            .pairs
            .iter()
            .map(|(x, y)| Ok((index(x)?, index(y)?)))
            .collect();
    }
    let base = cells.iter().position(|c| c.label == "dynamic").unwrap_or(0);
    Ok((0..cells.len())
        .filter(|&i| i != base)
        .map(|i| (base, i))
        .collect())
}

fn compare(
    cells: &[&Cell],
    pairs: &[(usize, usize)],
    config: &Bootstrap,
) -> Result<Vec<PairStats>, ReportError> {
    let metric = METRICS[0];
    let mut out = pairs
        .par_iter()
        .map(|&(x, y)| pair_stats(cells[x], cells[y], metric, config))
        .collect::<Result<Vec<_>, _>>()?;
    if !out.is_empty() {
        let p: Vec<f64> = out.iter().map(|p| p.welch.p_value).collect();
        let adjusted = holm_bonferroni(&p).map_err(|e| ReportError::stats("pairs", metric, e))?;
        for (pair, p) in out.iter_mut().zip(adjusted) {
            pair.holm_p = p;
        }
    }
    Ok(out)
}

fn pair_stats(
    x: &Cell,
    y: &Cell,
    metric: &str,
    config: &Bootstrap,
) -> Result<PairStats, ReportError> {
    let (sx, sy) = (sample(x, metric)?, sample(y, metric)?);
    let label = format!("{} vs {}", x.label, y.label);
    let improvement = probability_of_improvement_ci(&sx, &sy, config)
        .map_err(|e| ReportError::stats(&label, metric, e))?;
    let values = |s: &Sample| s.scores().collect::<Vec<f64>>();
    let (vx, vy) = (values(&sx), values(&sy));
    let welch = match welch_t_test(&vx, &vy) {
        Err(lida_stats::StatsError::Undefined { .. }) => constant_welch(&vx, &vy),
        other => other.map_err(|e| ReportError::stats(&label, metric, e))?,
    };
    Ok(PairStats {
        x: x.label.clone(),
        y: y.label.clone(),
        metric: metric.to_owned(),
        improvement,
        welch,
        holm_p: f64::NAN,
    })
}

/// Welch's test where both samples are constant (a sweep's cells can be: a world where no box
/// moves gives 0 in every run): equal values differ by nothing (t = 0, p = 1), different ones
/// without any doubt (t = ±∞, p = 0).
fn constant_welch(x: &[f64], y: &[f64]) -> WelchTest {
    let d = x.first().copied().unwrap_or(0.0) - y.first().copied().unwrap_or(0.0);
    let (t, p_value) = if d == 0.0 {
        (0.0, 1.0)
    } else {
        (d.signum() * f64::INFINITY, 0.0)
    };
    WelchTest {
        mean_difference: d,
        t,
        df: (x.len() + y.len()).saturating_sub(2) as f64,
        p_value,
    }
}

/// The paper's ordering on box distance, if the six paper conditions are all cells.
fn paper(cells: &[&Cell], config: &Bootstrap) -> Result<Option<PaperStats>, ReportError> {
    let mut claimed: Vec<(&str, f64)> = lida_experiment::PAPER_TABLE1.to_vec();
    claimed.sort_by(|a, b| b.1.total_cmp(&a.1));
    let found: Option<Vec<&Cell>> = claimed
        .iter()
        .map(|(name, _)| cells.iter().find(|c| c.label == *name).copied())
        .collect();
    let Some(found) = found else {
        return Ok(None);
    };
    let metric = METRICS[0];
    let samples = found
        .iter()
        .map(|c| sample(c, metric))
        .collect::<Result<Vec<_>, _>>()?;
    let refs: Vec<&Sample> = samples.iter().collect();
    let ordering = ordering_probability(&refs, Statistic::Mean, config)
        .map_err(|e| ReportError::stats("paper ordering", metric, e))?;
    let ours: Vec<f64> = samples.iter().map(lida_stats::mean).collect();
    let theirs: Vec<f64> = claimed.iter().map(|(_, d)| *d).collect();
    let kendall_tau = kendall_tau_b(&ours, &theirs)
        .map_err(|e| ReportError::stats("paper ranking", metric, e))?;
    let conditions = claimed
        .iter()
        .zip(&ours)
        .map(|((name, paper), ours)| (name.to_string(), *ours, *paper))
        .collect();
    Ok(Some(PaperStats {
        conditions,
        ordering,
        kendall_tau,
    }))
}
