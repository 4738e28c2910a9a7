//! The figures of a lab report, one of each kind per condition: sensitivity curves (each
//! policy's primary score on the tuning seeds against its main parameter, the other tuned
//! parameters at their best for that value; log x), β over the run (held-out, at the chosen
//! setting), and performance profiles of the held-out runs at the chosen settings.

use crate::Options;
use crate::ReportError;
use crate::chart::{self, Band, Figure, Point};
use crate::lab::{LabAnalysis, LabRuns};
use lida_lab::select::{Mode, cell_id, mean_over};
use lida_stats::{
    Bootstrap, Sample, Statistic, interval_estimate, performance_profile, thresholds,
};
use std::path::{Path, PathBuf};

/// Draws every figure into `dir`; returns the PNGs.
pub fn draw_all(
    runs: &LabRuns,
    a: &LabAnalysis,
    options: &Options,
    dir: &Path,
) -> Result<Vec<PathBuf>, ReportError> {
    let config = Bootstrap {
        resamples: options.resamples.min(2_000),
        ..Bootstrap::seeded(options.seed)
    };
    let mut out = signs(runs, a, &config, dir)?;
    for (c, condition) in a.conditions.iter().enumerate() {
        let slug = slug(condition);
        let bands = sensitivity(runs, c, &config);
        if !bands.is_empty() {
            let title = format!("Sensitivity, {condition} (tuning seeds)");
            let y = format!("mean {} (95% CI)", a.metric);
            let figure = Figure {
                title: &title,
                x_label: "the policy's main parameter",
                y_label: &y,
                log_x: true,
                trials: false,
                marks: &[],
            };
            out.push(chart::draw(
                &dir.join(format!("sensitivity_{slug}")),
                &figure,
                &bands,
            )?);
        }
        let bands = beta_curves(runs, a, c, &config);
        if !bands.is_empty() {
            let title = format!("β over the run, {condition} (held-out, chosen setting)");
            let figure = Figure {
                title: &title,
                x_label: "update",
                y_label: "mean β (95% CI)",
                log_x: false,
                trials: false,
                marks: &[],
            };
            out.push(chart::draw(
                &dir.join(format!("beta_{slug}")),
                &figure,
                &bands,
            )?);
        }
        let bands = profiles(runs, a, c, &config);
        if !bands.is_empty() {
            let title = format!("Performance profile, {condition} (held-out)");
            let x = format!("{} threshold τ", a.metric);
            let y = if a.higher_is_better {
                "fraction of runs above τ"
            } else {
                "fraction of runs at or below τ"
            };
            let figure = Figure {
                title: &title,
                x_label: &x,
                y_label: y,
                log_x: false,
                trials: false,
                marks: &[],
            };
            out.push(chart::draw(
                &dir.join(format!("profile_{slug}")),
                &figure,
                &bands,
            )?);
        }
    }
    Ok(out)
}

/// A file stem for a condition's label, with no dot (the figure's extension is set on it):
/// `z=0.9 σ=0` → `z_0_9_sigma_0`.
fn slug(label: &str) -> String {
    let named = label.replace('σ', "sigma").replace('ε', "epsilon");
    named
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect()
}

fn mean_ci(values: Vec<f64>, config: &Bootstrap) -> Option<(f64, f64, f64)> {
    let sample = Sample::from_runs(values.into_iter().filter(|v| v.is_finite()).collect()).ok()?;
    let e = interval_estimate(&sample, Statistic::Mean, config).ok()?;
    Some((e.point, e.ci.low, e.ci.high))
}

/// Per policy with a main parameter: at each of its values, the best setting's mean.
fn sensitivity(runs: &LabRuns, c: usize, config: &Bootstrap) -> Vec<Band> {
    let plan = &runs.plan;
    let cells = plan.cells();
    let metric = plan.task().metric();
    let scores = lida_lab::run::primary(&runs.outcomes, metric.name);
    let mut bands = Vec::new();
    for (p, policy) in plan.policies.iter().enumerate() {
        let Some(main) = &policy.main else { continue };
        let mut values: Vec<f64> = policy.settings.iter().map(|s| s[main]).collect();
        values.sort_by(f64::total_cmp);
        values.dedup();
        let mut points: Vec<Point> = Vec::new();
        for v in values {
            let best = (0..policy.settings.len())
                .filter(|&s| policy.settings[s][main] == v)
                .map(|s| (s, mean_over(&scores, cell_id(&cells, p, s, c), &plan.tune)))
                .filter(|(_, m)| m.is_finite())
                .max_by(|x, y| {
                    if metric.higher_is_better {
                        x.1.total_cmp(&y.1)
                    } else {
                        y.1.total_cmp(&x.1)
                    }
                });
            let Some((s, _)) = best else { continue };
            let id = cell_id(&cells, p, s, c);
            let vals = plan
                .tune
                .iter()
                .filter_map(|seed| scores.get(&(id, *seed)).copied())
                .collect();
            if let Some((m, lo, hi)) = mean_ci(vals, config) {
                points.push((v, m, lo, hi));
            }
        }
        if points.len() > 1 {
            bands.push(Band {
                name: format!("{} ({main})", policy.label),
                points,
            });
        }
    }
    bands
}

/// Per policy at its per-condition choice: the mean β of each bin over the held-out runs.
fn beta_curves(runs: &LabRuns, a: &LabAnalysis, c: usize, config: &Bootstrap) -> Vec<Band> {
    let plan = &runs.plan;
    let cells = plan.cells();
    let length = f64::from(plan.task().length());
    let mut bands = Vec::new();
    for row in a.rows.iter().filter(|r| r.mode == Mode::PerCondition) {
        let choice = runs
            .choices
            .iter()
            .find(|ch| ch.policy == row.policy && ch.mode == row.mode);
        let Some(choice) = choice else { continue };
        let id = cell_id(&cells, row.policy, choice.settings[c], c);
        let curves: Vec<&Vec<f64>> = (plan.eval.iter())
            .filter_map(|s| runs.outcomes.get(&(id, *s)))
            .filter_map(|o| o.curves.get("beta"))
            .collect();
        let bins = curves.iter().map(|v| v.len()).min().unwrap_or(0);
        let points: Vec<Point> = (0..bins)
            .filter_map(|b| {
                let x = (b as f64 + 0.5) * length / bins as f64;
                mean_ci(curves.iter().map(|v| v[b]).collect(), config)
                    .map(|(m, lo, hi)| (x, m, lo, hi))
            })
            .collect();
        if points.len() > 1 {
            let name = format!("{} {}", row.label, row.chosen[c]);
            bands.push(Band { name, points });
        }
    }
    bands
}

/// Per policy at its per-condition choice: the fraction of held-out runs beyond each τ.
fn profiles(runs: &LabRuns, a: &LabAnalysis, c: usize, config: &Bootstrap) -> Vec<Band> {
    let metric = runs.plan.task().metric();
    let rows: Vec<(&str, Vec<f64>)> = (a.rows.iter())
        .filter(|r| r.mode == Mode::PerCondition)
        .filter_map(|r| {
            let ch = runs
                .choices
                .iter()
                .find(|ch| ch.policy == r.policy && ch.mode == r.mode)?;
            let v = crate::lab::held_out(runs, r.policy, ch.settings[c], c, metric.name);
            Some((
                r.label.as_str(),
                v.into_iter().filter(|x| x.is_finite()).collect(),
            ))
        })
        .collect();
    let all: Vec<f64> = rows.iter().flat_map(|(_, v)| v.iter().copied()).collect();
    let (lo, hi) = all
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &x| {
            (l.min(x), h.max(x))
        });
    let Ok(taus) = thresholds(lo, hi, 40) else {
        return Vec::new();
    };
    let mut bands = Vec::new();
    for (name, values) in rows {
        let Ok(sample) = Sample::from_runs(values) else {
            continue;
        };
        let Ok(points) = performance_profile(&sample, &taus, config) else {
            continue;
        };
        let points = points
            .iter()
            .map(|p| {
                if metric.higher_is_better {
                    (p.tau, p.fraction, p.ci.low, p.ci.high)
                } else {
                    (p.tau, 1.0 - p.fraction, 1.0 - p.ci.high, 1.0 - p.ci.low)
                }
            })
            .collect();
        bands.push(Band {
            name: name.to_owned(),
            points,
        });
    }
    bands
}

/// The sign measures of the errors (docs/findings.md) a figure each, against the first shared
/// condition parameter (Herzfeld's z): the paper's rule and the constant at their per-condition
/// choices, one line per group of the other parameters (σ).
fn signs(
    runs: &LabRuns,
    a: &LabAnalysis,
    config: &Bootstrap,
    dir: &Path,
) -> Result<Vec<PathBuf>, ReportError> {
    let plan = &runs.plan;
    let Some(axis) = plan.file.spec.share.first() else {
        return Ok(Vec::new());
    };
    let mut out = Vec::new();
    for (measure, what) in [
        ("p_same", "P(same sign as the previous error)"),
        ("sign_lag1", "lag-1 sign correlation"),
        ("t_drift", "t's drift per update"),
    ] {
        let mut bands = Vec::new();
        let rows = a.rows.iter().filter(|r| {
            r.mode == Mode::PerCondition
                && ["dynamic", "constant"].contains(&plan.policies[r.policy].entry.policy.as_str())
        });
        for row in rows {
            let Some(choice) = runs
                .choices
                .iter()
                .find(|ch| ch.policy == row.policy && ch.mode == row.mode)
            else {
                continue;
            };
            for group in lida_lab::select::groups(plan) {
                let mut points: Vec<Point> = group
                    .iter()
                    .filter_map(|&c| {
                        let x = plan.conditions[c].values[axis];
                        let v =
                            crate::lab::held_out(runs, row.policy, choice.settings[c], c, measure);
                        mean_ci(v, config).map(|(m, lo, hi)| (x, m, lo, hi))
                    })
                    .collect();
                points.sort_by(|p, q| p.0.total_cmp(&q.0));
                let others: Vec<String> = (plan.conditions[group[0]].values.iter())
                    .filter(|(k, _)| *k != axis)
                    .map(|(k, v)| format!("{k}={v}"))
                    .collect();
                if points.len() > 1 {
                    bands.push(Band {
                        name: format!("{} {}", row.label, others.join(" ")),
                        points,
                    });
                }
            }
        }
        if !bands.is_empty() {
            let title = format!("{what} (held-out, chosen setting)");
            let figure = Figure {
                title: &title,
                x_label: axis,
                y_label: what,
                log_x: false,
                trials: false,
                marks: &[],
            };
            out.push(chart::draw(
                &dir.join(format!("signs_{measure}")),
                &figure,
                &bands,
            )?);
        }
    }
    Ok(out)
}
