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
        out.extend(sensitivity_figure(runs, a, c, &config, dir)?);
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

/// The sensitivity curves of condition `c`, if any policy has a main parameter.
fn sensitivity_figure(
    runs: &LabRuns,
    a: &LabAnalysis,
    c: usize,
    config: &Bootstrap,
    dir: &Path,
) -> Result<Option<PathBuf>, ReportError> {
    let condition = &a.conditions[c];
    let mut bands = sensitivity(runs, c, config);
    if bands.is_empty() {
        return Ok(None);
    }
    let title = match clip_worse(&mut bands, a.higher_is_better) {
        Some(cap) => format!(
            "Sensitivity, {condition} (tuning seeds; worse than {} drawn at it)",
            chart::tick_label(cap, cap)
        ),
        None => format!("Sensitivity, {condition} (tuning seeds)"),
    };
    let y = format!("mean {} (95% CI)", a.metric);
    let figure = Figure {
        title: &title,
        x_label: "the policy's main parameter",
        y_label: &y,
        log_x: true,
        trials: false,
        marks: &[],
    };
    let stem = dir.join(format!("sensitivity_{}", slug(condition)));
    Ok(Some(chart::draw(&stem, &figure, &bands)?))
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

/// How far past the median point a lower-is-better sensitivity curve is drawn: a setting
/// whose mean is worse than `CLIP` × the (lower) median of every point's mean is drawn at that value.
const CLIP: f64 = 5.0;

/// Keeps a sensitivity figure readable when some settings diverge (a mean of 1e275 would set
/// the scale and flatten every other curve): for a lower-is-better score, every estimate and
/// bound above [`CLIP`] × the median of the points' estimates is drawn at that cap. Returns
/// the cap if any point was clipped. A higher-is-better score (a bandit's reward) is bounded
/// by its task and left alone.
fn clip_worse(bands: &mut [Band], higher_is_better: bool) -> Option<f64> {
    if higher_is_better {
        return None;
    }
    let mut means: Vec<f64> = (bands.iter().flat_map(|b| &b.points))
        .map(|p| p.1)
        .filter(|m| m.is_finite())
        .collect();
    means.sort_by(f64::total_cmp);
    let median = *means.get(means.len().checked_sub(1)? / 2)?;
    let cap = CLIP * median;
    if cap <= 0.0 || !(bands.iter().flat_map(|b| &b.points)).any(|p| p.1.max(p.3) > cap) {
        return None;
    }
    for point in bands.iter_mut().flat_map(|b| &mut b.points) {
        for v in [&mut point.1, &mut point.2, &mut point.3] {
            if *v > cap {
                *v = cap;
            }
        }
    }
    Some(cap)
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

#[cfg(test)]
mod tests {
    use super::*;

    fn band(means: &[f64]) -> Band {
        let points = (means.iter().enumerate())
            .map(|(i, &m)| (i as f64, m, m * 0.9, m * 1.1))
            .collect();
        Band {
            name: "b".into(),
            points,
        }
    }

    #[test]
    fn diverged_settings_are_drawn_at_five_times_the_median_and_said() {
        // (means, higher is better, the cap, the drawn means)
        type Case = (&'static [f64], bool, Option<f64>, &'static [f64]);
        let cases: &[Case] = &[
            (
                &[3.4, 3.6, 4.0, 1e275],
                false,
                Some(18.0),
                &[3.4, 3.6, 4.0, 18.0],
            ),
            (&[3.4, 3.6, 4.0, 5.0], false, None, &[3.4, 3.6, 4.0, 5.0]),
            (&[0.1, 0.2, 1e9], true, None, &[0.1, 0.2, 1e9]),
            (
                &[f64::NAN, 2.0, 1e300],
                false,
                Some(10.0),
                &[f64::NAN, 2.0, 10.0],
            ),
            (&[], false, None, &[]),
        ];
        for (means, higher, cap, drawn) in cases {
            let mut bands = vec![band(means)];
            assert_eq!(clip_worse(&mut bands, *higher), *cap, "{means:?}");
            let got: Vec<f64> = bands[0].points.iter().map(|p| p.1).collect();
            assert_eq!(format!("{got:?}"), format!("{drawn:?}"), "{means:?}");
            let bounded =
                cap.is_none_or(|c| bands[0].points.iter().all(|p| p.3.is_nan() || p.3 <= c));
            assert!(bounded, "{means:?}: a bound above the cap");
        }
    }
}
