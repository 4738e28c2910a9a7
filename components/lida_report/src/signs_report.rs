//! The sign measures ([`crate::signs`]) of a directory of traces: `DIR/traces/<group>/*.jsonl`
//! (one `lida run --trace` per file, a group per condition) gives `DIR/signs.md`,
//! `DIR/signs.json` and, per group, `figures/signs_lags_<group>` (P(same) against the lag,
//! pooled and within an entry, per FSM) and `figures/signs_t_<group>` (`.` and `@` as `_`) (t = n − 2s against the
//! FSM's update number). Every number is a mean over the group's runs with a 95% bootstrap
//! interval.

use crate::ReportError;
use crate::analysis::Options;
use crate::chart::{self, Band, Figure};
use crate::signs::{FsmSigns, Pairs, Update, measure_run};
use lida_stats::{Bootstrap, Estimate, Sample, Statistic, interval_estimate};
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// Lags of the figures.
const LAGS: usize = 10;
/// Points of a t curve.
const T_POINTS: usize = 60;

/// One FSM of one group: the measures as means over runs with their intervals.
#[derive(Clone, Debug, Serialize)]
pub struct FsmSummary {
    /// Runs of the group.
    pub runs: usize,
    /// Updates per run (mean).
    pub updates: f64,
    /// Errors (δ ≠ 0) per run (mean).
    pub errors: f64,
    /// Pooled P(same), lag 1.
    pub p_same_pooled: Option<Estimate>,
    /// Pooled r₁.
    pub r1_pooled: Option<Estimate>,
    /// Within-entry P(same), lag 1.
    pub p_same_entry: Option<Estimate>,
    /// Within-entry r₁ of the pooled pairs around one mean (reads bias differences between
    /// entries as correlation; kept for the record, not printed).
    pub r1_entry: Option<Estimate>,
    /// Within-entry P(same) if each entry's signs were independent with its own bias.
    pub p_same_independent: Option<Estimate>,
    /// The within-entry shuffle's mean P(same).
    pub p_same_shuffle: Option<Estimate>,
    /// The permutation p-value of the within-entry P(same), per run.
    pub shuffle_p: Option<Estimate>,
    /// The lag-1 correlation demeaned per entry, visit-weighted.
    pub r1_demeaned: Option<Estimate>,
    /// t's drift per update.
    pub drift: Option<Estimate>,
}

/// Reads one trace.
fn read_trace(path: &Path) -> Result<Vec<Update>, ReportError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| ReportError::Trace(path.into(), e.to_string()))?;
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| {
            serde_json::from_str(l).map_err(|e| {
                let at = PathBuf::from(format!("{}:{}", path.display(), i + 1));
                ReportError::Trace(at, format!("not a trace line: {e}"))
            })
        })
        .collect()
}

/// The groups under `traces`: each subdirectory with its `.jsonl` files, sorted.
fn groups(traces: &Path) -> Result<BTreeMap<String, Vec<PathBuf>>, ReportError> {
    let list = |dir: &Path| -> Result<Vec<PathBuf>, ReportError> {
        let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
            .map_err(|e| ReportError::Trace(dir.into(), e.to_string()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .collect();
        v.sort();
        Ok(v)
    };
    let mut out = BTreeMap::new();
    for dir in list(traces)?.into_iter().filter(|p| p.is_dir()) {
        let files: Vec<PathBuf> = list(&dir)?
            .into_iter()
            .filter(|p| p.extension().is_some_and(|e| e == "jsonl"))
            .collect();
        if !files.is_empty() {
            let name = dir.file_name().unwrap_or_default().to_string_lossy();
            out.insert(name.into_owned(), files);
        }
    }
    Ok(out)
}

fn estimate(values: impl Iterator<Item = Option<f64>>, config: &Bootstrap) -> Option<Estimate> {
    let v: Vec<f64> = values.flatten().filter(|x| x.is_finite()).collect();
    interval_estimate(&Sample::from_runs(v).ok()?, Statistic::Mean, config).ok()
}

fn summarise(runs: &[&FsmSigns], config: &Bootstrap) -> FsmSummary {
    let mean = |f: fn(&FsmSigns) -> usize| {
        runs.iter().map(|r| f(r) as f64).sum::<f64>() / runs.len().max(1) as f64
    };
    let of = |f: fn(&FsmSigns) -> Option<f64>| estimate(runs.iter().map(|r| f(r)), config);
    FsmSummary {
        runs: runs.len(),
        updates: mean(|r| r.updates),
        errors: mean(|r| r.errors),
        p_same_pooled: of(|r| r.pooled[0].p_same()),
        r1_pooled: of(|r| r.pooled[0].r()),
        p_same_entry: of(|r| r.entry[0].p_same()),
        r1_entry: of(|r| r.entry[0].r()),
        p_same_independent: of(|r| r.nulls.independent),
        p_same_shuffle: of(|r| r.nulls.shuffle),
        shuffle_p: of(|r| r.nulls.shuffle_p),
        r1_demeaned: of(|r| r.nulls.r1_demeaned),
        drift: of(FsmSigns::drift),
    }
}

/// Every group's runs, measured: group → FSM → runs.
type Measured = BTreeMap<String, BTreeMap<String, Vec<FsmSigns>>>;

fn measure_all(traces: &Path) -> Result<Measured, ReportError> {
    let mut out: Measured = BTreeMap::new();
    for (group, files) in groups(traces)? {
        let runs = files
            .par_iter()
            .map(|f| Ok(measure_run(&read_trace(f)?, LAGS)))
            .collect::<Result<Vec<_>, ReportError>>()?;
        let fsms = out.entry(group).or_default();
        for run in runs {
            for (fsm, m) in run {
                fsms.entry(fsm).or_default().push(m);
            }
        }
    }
    Ok(out)
}

/// What the sign report wrote.
#[derive(Debug)]
pub struct SignsReport {
    /// group → FSM → summary.
    pub groups: BTreeMap<String, BTreeMap<String, FsmSummary>>,
    /// `signs.md`.
    pub markdown: PathBuf,
    /// The figures' PNGs.
    pub figures: Vec<PathBuf>,
}

/// Reads `dir/traces/<group>/*.jsonl` and writes `dir/signs.md`, `dir/signs.json` and the
/// figures into `dir/figures/`.
pub fn report(dir: &Path, options: &Options) -> Result<SignsReport, ReportError> {
    let config = &Bootstrap {
        resamples: options.resamples,
        ..Bootstrap::seeded(options.seed)
    };
    let measured = measure_all(&dir.join("traces"))?;
    let groups: BTreeMap<String, BTreeMap<String, FsmSummary>> = measured
        .iter()
        .map(|(g, fsms)| {
            let s = fsms
                .iter()
                .map(|(f, runs)| {
                    (
                        f.clone(),
                        summarise(&runs.iter().collect::<Vec<_>>(), config),
                    )
                })
                .collect();
            (g.clone(), s)
        })
        .collect();
    let figures_dir = dir.join("figures");
    std::fs::create_dir_all(&figures_dir)
        .map_err(|e| ReportError::Write(figures_dir.clone(), e))?;
    let band_config = Bootstrap {
        resamples: 300,
        ..*config
    };
    let mut figures = Vec::new();
    for (group, fsms) in &measured {
        figures.push(lag_figure(&figures_dir, group, fsms, &band_config)?);
        figures.push(t_figure(&figures_dir, group, fsms, &band_config)?);
    }
    let markdown = dir.join("signs.md");
    let text = render(&groups, &figures, dir);
    std::fs::write(&markdown, text).map_err(|e| ReportError::Write(markdown.clone(), e))?;
    let json = dir.join("signs.json");
    let numbers = serde_json::to_string_pretty(&groups).unwrap_or_default();
    std::fs::write(&json, numbers).map_err(|e| ReportError::Write(json.clone(), e))?;
    Ok(SignsReport {
        groups,
        markdown,
        figures,
    })
}

fn band(name: String, xs: &[f64], series: &[Vec<Option<f64>>], config: &Bootstrap) -> Band {
    let points = xs
        .iter()
        .enumerate()
        .filter_map(|(i, &x)| {
            let e = estimate(series.iter().map(|s| s.get(i).copied().flatten()), config)?;
            Some((x, e.point, e.ci.low, e.ci.high))
        })
        .collect();
    Band { name, points }
}

fn lag_figure(
    dir: &Path,
    group: &str,
    fsms: &BTreeMap<String, Vec<FsmSigns>>,
    config: &Bootstrap,
) -> Result<PathBuf, ReportError> {
    let xs: Vec<f64> = (1..=LAGS).map(|k| k as f64).collect();
    let p = |pairs: &[Pairs]| pairs.iter().map(Pairs::p_same).collect::<Vec<_>>();
    let mut bands = Vec::new();
    for (fsm, runs) in fsms {
        let pooled: Vec<_> = runs.iter().map(|r| p(&r.pooled)).collect();
        let entry: Vec<_> = runs.iter().map(|r| p(&r.entry)).collect();
        bands.push(band(format!("{fsm}, pooled"), &xs, &pooled, config));
        bands.push(band(format!("{fsm}, in an entry"), &xs, &entry, config));
    }
    let title = format!("P(same sign k errors apart): {group}");
    let figure = Figure {
        title: &title,
        x_label: "lag k (errors apart)",
        y_label: "P(same sign), mean over runs",
        log_x: false,
        trials: false,
        marks: &[],
    };
    chart::draw(
        &dir.join(format!("signs_lags_{}", file_name(group))),
        &figure,
        &bands,
    )
}

fn t_figure(
    dir: &Path,
    group: &str,
    fsms: &BTreeMap<String, Vec<FsmSigns>>,
    config: &Bootstrap,
) -> Result<PathBuf, ReportError> {
    let mut bands = Vec::new();
    for (fsm, runs) in fsms {
        let len = runs.iter().map(|r| r.t.len()).min().unwrap_or(0);
        let every = len.div_ceil(T_POINTS).max(1);
        let at: Vec<usize> = (0..len).step_by(every).collect();
        let xs: Vec<f64> = at.iter().map(|&i| (i + 1) as f64).collect();
        let series: Vec<Vec<Option<f64>>> = runs
            .iter()
            .map(|r| at.iter().map(|&i| Some(r.t[i])).collect())
            .collect();
        bands.push(band(fsm.clone(), &xs, &series, config));
    }
    let title = format!("t = n − 2s of the paper's rule: {group}");
    let figure = Figure {
        title: &title,
        x_label: "the FSM's update number",
        y_label: "t, mean over runs",
        log_x: false,
        trials: false,
        marks: &[],
    };
    chart::draw(
        &dir.join(format!("signs_t_{}", file_name(group))),
        &figure,
        &bands,
    )
}

/// A group's name as part of a file name: `.` (an extension to `Path`) and `@` become `_`.
fn file_name(group: &str) -> String {
    group.replace(['.', '@'], "_")
}

fn cell(e: &Option<Estimate>) -> String {
    e.map_or_else(
        || "–".into(),
        |e| format!("{:.3} [{:.3}, {:.3}]", e.point, e.ci.low, e.ci.high),
    )
}

fn render(
    groups: &BTreeMap<String, BTreeMap<String, FsmSummary>>,
    figures: &[PathBuf],
    dir: &Path,
) -> String {
    let mut md = String::from(
        "# Sign measures of the errors\n\nMade by `lida report` from `traces/<group>/*.jsonl` \
         (definitions: docs/findings.md, \"Sign measures of the errors\"). Mean over runs, \
         95% bootstrap interval. Within an entry: the observed P(same); what independent signs \
         with each entry's own bias would give, p̂² + (1 − p̂)²; the mean of a within-entry \
         shuffle and the fraction of 200 shuffles reaching the observed (per run, averaged); \
         r₁ demeaned per entry, visit-weighted.\n\n| group | FSM | runs | updates | errors \
         | P(same) pooled | r₁ pooled | P(same) in an entry | independent p̂² + (1 − p̂)² \
         | shuffle mean | shuffle p | r₁ demeaned per entry | t's drift per update |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for (group, fsms) in groups {
        for (fsm, s) in fsms {
            let _ = writeln!(
                md,
                "| {group} | {fsm} | {} | {:.0} | {:.0} | {} | {} | {} | {} | {} | {} | {} | {} |",
                s.runs,
                s.updates,
                s.errors,
                cell(&s.p_same_pooled),
                cell(&s.r1_pooled),
                cell(&s.p_same_entry),
                cell(&s.p_same_independent),
                cell(&s.p_same_shuffle),
                cell(&s.shuffle_p),
                cell(&s.r1_demeaned),
                cell(&s.drift)
            );
        }
    }
    md.push('\n');
    for f in figures {
        let rel = f.strip_prefix(dir).unwrap_or(f);
        let _ = writeln!(md, "![{}]({})\n", rel.display(), rel.display());
    }
    md
}
