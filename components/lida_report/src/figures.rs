//! The report's figures: box distance against each axis's values, learning curves per trial,
//! β per trial for each FSM, the paper's Figure 5 with IQM bands, and performance profiles.
//! Bands are 95% stratified bootstrap intervals of the IQM across seeds (the profile's, of the
//! share of runs above each threshold).

use crate::ReportError;
use crate::analysis::{Analysis, Options};
use crate::chart::{self, Band, Figure};
use crate::db::{Cell, METRICS};
use lida_stats::{
    Bootstrap, Sample, Statistic, interval_estimate, performance_profile, thresholds,
};
use rayon::prelude::*;
use serde_json::Value;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// Resamples of the bands of curves: a band is for the eye, and a figure has many points, so
/// fewer than the tables' intervals (whose numbers are read).
const CURVE_RESAMPLES: usize = 300;
/// Most points of a curve along x (Figure 5's reward curves have one per sample).
const CURVE_POINTS: usize = 20;

/// A figure written, with what it shows.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Written {
    /// Its PNG (the SVG is beside it).
    pub png: PathBuf,
    /// One line on what it shows.
    pub caption: String,
}

fn iqm_band(values: Vec<f64>, config: &Bootstrap) -> Option<(f64, f64, f64)> {
    let values: Vec<f64> = values.into_iter().filter(|v| v.is_finite()).collect();
    let e = interval_estimate(&Sample::from_runs(values).ok()?, Statistic::Iqm, config).ok()?;
    Some((e.point, e.ci.low, e.ci.high))
}

/// One band per cell of `per_run(run)[i]` against `x(i, len)`, the IQM across the cell's runs.
fn curves(
    cells: &[Cell],
    config: &Bootstrap,
    per_run: impl Fn(&crate::db::Run) -> Vec<f64> + Sync,
    x: impl Fn(usize, usize) -> f64 + Sync,
) -> Vec<Band> {
    let cells: Vec<&Cell> = cells.iter().filter(|c| !c.runs.is_empty()).collect();
    cells
        .par_iter()
        .map(|cell| {
            let series: Vec<Vec<f64>> = cell.runs.iter().map(&per_run).collect();
            let len = series.iter().map(Vec::len).min().unwrap_or(0);
            let every = len.div_ceil(CURVE_POINTS).max(1);
            // The last point always, then every `every`-th back from it.
            let mut at: Vec<usize> = (0..len).rev().step_by(every).collect();
            at.reverse();
            let points = at
                .into_iter()
                .filter_map(|i| {
                    let (y, lo, hi) = iqm_band(series.iter().map(|s| s[i]).collect(), config)?;
                    Some((x(i, len), y, lo, hi))
                })
                .collect();
            Band {
                name: cell.label.clone(),
                points,
            }
        })
        .collect()
}

/// Draws every figure into `dir`.
pub fn draw_all(
    cells: &[Cell],
    analysis: &Analysis,
    options: &Options,
    dir: &Path,
    marks: &[chart::Mark],
) -> Result<Vec<Written>, ReportError> {
    let config = Bootstrap {
        resamples: CURVE_RESAMPLES,
        ..Bootstrap::seeded(options.seed)
    };
    let mut out = axis_figures(cells, analysis, dir)?;
    let fig = |title, x_label, y_label, trials: bool| Figure {
        title,
        x_label,
        y_label,
        log_x: false,
        trials,
        marks: if trials { marks } else { &[] },
    };
    let learning = curves(
        cells,
        &config,
        |r| r.trial_distance.clone(),
        |i, _| i as f64,
    );
    let png = chart::draw(
        &dir.join("learning_curves"),
        &fig(
            "Box distance per trial",
            "trial (from 0)",
            "box distance (m), IQM",
            true,
        ),
        &learning,
    )?;
    out.push(Written {
        png,
        caption: "Learning curves: box distance per trial (IQM across seeds, 95% CI)".into(),
    });
    let reward = curves(
        cells,
        &config,
        |r| r.reward_curve.clone(),
        |i, n| (i + 1) as f64 / n as f64,
    );
    let png = chart::draw(
        &dir.join("figure5_iqm"),
        &fig(
            "Pusher's average reward (paper Fig. 5), IQM",
            "completed proportion of all steps",
            "average reward so far",
            false,
        ),
        &reward,
    )?;
    out.push(Written {
        png,
        caption: "The paper's Figure 5 with IQM bands across seeds".into(),
    });
    out.extend(beta_figures(cells, &config, dir, marks)?);
    out.push(profile_figure(cells, &config, dir)?);
    Ok(out)
}

fn beta_figures(
    cells: &[Cell],
    config: &Bootstrap,
    dir: &Path,
    marks: &[chart::Mark],
) -> Result<Vec<Written>, ReportError> {
    let fsms: BTreeSet<String> = cells
        .iter()
        .flat_map(|c| c.runs.iter())
        .flat_map(|r| r.trial_beta.iter().flat_map(|t| t.keys().cloned()))
        .collect();
    let mut out = Vec::new();
    for fsm in fsms {
        let beta = |r: &crate::db::Run| {
            r.trial_beta
                .iter()
                .map(|t| t.get(&fsm).copied().unwrap_or(f64::NAN))
                .collect()
        };
        let bands = curves(cells, config, beta, |i, _| i as f64);
        let title = format!("Mean β per trial: FSM {fsm}");
        let figure = Figure {
            title: &title,
            x_label: "trial (from 0)",
            y_label: "mean β, IQM",
            log_x: false,
            trials: true,
            marks,
        };
        let png = chart::draw(&dir.join(format!("beta_{fsm}")), &figure, &bands)?;
        out.push(Written {
            png,
            caption: format!("β over trials, FSM `{fsm}` (IQM of each run's mean β, 95% CI)"),
        });
    }
    Ok(out)
}

fn profile_figure(cells: &[Cell], config: &Bootstrap, dir: &Path) -> Result<Written, ReportError> {
    let metric = METRICS[0];
    let max = cells
        .iter()
        .flat_map(|c| c.runs.iter().map(|r| r.metrics[metric]))
        .filter(|v| v.is_finite())
        .fold(0.0_f64, f64::max);
    let taus =
        thresholds(0.0, max.max(1e-9), 51).map_err(|e| ReportError::stats("profile", metric, e))?;
    let cells: Vec<&Cell> = cells.iter().filter(|c| !c.runs.is_empty()).collect();
    let bands = cells
        .par_iter()
        .map(|cell| {
            let sample = crate::analysis::sample(cell, metric)?;
            let profile = performance_profile(&sample, &taus, config)
                .map_err(|e| ReportError::stats(&cell.label, metric, e))?;
            let points = profile
                .iter()
                .map(|p| (p.tau, p.fraction, p.ci.low, p.ci.high));
            Ok(Band {
                name: cell.label.clone(),
                points: points.collect(),
            })
        })
        .collect::<Result<Vec<_>, ReportError>>()?;
    let figure = Figure {
        title: "Performance profile: box distance",
        x_label: "box distance τ (m)",
        y_label: "fraction of runs > τ",
        log_x: false,
        trials: false,
        marks: &[],
    };
    let png = chart::draw(&dir.join("profile_box_distance"), &figure, &bands)?;
    Ok(Written {
        png,
        caption: "Performance profiles of box distance (95% CI bands)".into(),
    })
}

/// For each override path with two or more numeric values: box distance's IQM against the
/// value, one line per rest of the cell (its label without that path).
fn axis_figures(
    cells: &[Cell],
    analysis: &Analysis,
    dir: &Path,
) -> Result<Vec<Written>, ReportError> {
    let paths: BTreeSet<&String> = cells.iter().flat_map(|c| c.overrides.keys()).collect();
    let mut out = Vec::new();
    for path in paths {
        let mut lines: Vec<Band> = Vec::new();
        for (cell, stats) in cells
            .iter()
            .filter(|c| !c.runs.is_empty())
            .zip(&analysis.cells)
        {
            let Some(x) = cell.overrides.get(path).and_then(Value::as_f64) else {
                continue;
            };
            let rest: Vec<String> = cell
                .overrides
                .iter()
                .filter(|(p, _)| *p != path)
                .map(|(p, v)| format!("{p}={v}"))
                .collect();
            let name = if rest.is_empty() {
                "all".to_owned()
            } else {
                rest.join(" ")
            };
            let iqm = stats.metrics[METRICS[0]].iqm;
            let point = (x, iqm.point, iqm.ci.low, iqm.ci.high);
            match lines.iter_mut().find(|l| l.name == name) {
                Some(line) => line.points.push(point),
                None => lines.push(Band {
                    name,
                    points: vec![point],
                }),
            }
        }
        lines.retain(|l| l.points.len() >= 2);
        if lines.is_empty() {
            continue;
        }
        for line in &mut lines {
            line.points.sort_by(|a, b| a.0.total_cmp(&b.0));
        }
        let xs: Vec<f64> = lines
            .iter()
            .flat_map(|l| l.points.iter().map(|p| p.0))
            .collect();
        let stem = path.replace(['.', ':', '*', '/'], "_");
        let figure = Figure {
            title: path,
            x_label: path,
            y_label: "box distance (m), IQM",
            log_x: chart::spans_decades(&xs),
            trials: false,
            marks: &[],
        };
        let png = chart::draw(&dir.join(format!("axis_{stem}")), &figure, &lines)?;
        out.push(Written {
            png,
            caption: format!("Box distance against `{path}` (IQM, 95% CI)"),
        });
    }
    Ok(out)
}
