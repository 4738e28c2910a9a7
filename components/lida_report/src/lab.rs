//! The report of a `lida lab` database: the choice of each policy's setting on the tuning
//! seeds (per condition, and shared across the file's `share` parameters), and the chosen
//! settings' scores on the held-out seeds (mean and IQM with 95% stratified bootstrap
//! intervals), their other measures, and the figures ([`crate::lab_figures`]): sensitivity
//! curves, β over the run, performance profiles. Everything is recomputed from the database.

use crate::{Options, ReportError};
use lida_lab::plan::Plan;
use lida_lab::select::{Choice, Mode, cell_id, choose};
use lida_lab::{LabFile, Metric, Outcome};
use lida_stats::{Bootstrap, Estimate, Sample, Statistic, interval_estimates};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// The runs of a lab database, with its plan.
pub struct LabRuns {
    /// The plan of the stored task file.
    pub plan: Plan,
    /// Every run's outcome by (cell, seed).
    pub outcomes: BTreeMap<(u32, u64), Outcome>,
    /// The choices made on the tuning seeds.
    pub choices: Vec<Choice>,
}

/// One row of the held-out table: a policy at its chosen settings.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// `constant`, `constant (shared across z)`, ...
    pub label: String,
    /// Index of the policy in the plan.
    pub policy: usize,
    /// How the settings were chosen.
    pub mode: Mode,
    /// Per condition: the chosen setting's values.
    pub chosen: Vec<String>,
    /// Per condition: the held-out mean of the primary score.
    pub mean: Vec<Option<Estimate>>,
    /// Per condition: its IQM.
    pub iqm: Vec<Option<Estimate>>,
    /// Per condition: held-out runs that failed (scored as no learning).
    pub failed: Vec<usize>,
    /// Per measure, per condition: the held-out mean.
    pub measures: BTreeMap<String, Vec<Option<f64>>>,
}

/// A lab report's numbers (`report.json`).
#[derive(Clone, Debug, Serialize)]
pub struct LabAnalysis {
    /// The experiment's name.
    pub name: String,
    /// The task.
    pub task: String,
    /// The primary score.
    pub metric: String,
    /// Whether more is better.
    pub higher_is_better: bool,
    /// The conditions' labels.
    pub conditions: Vec<String>,
    /// The rows, policy by policy.
    pub rows: Vec<Row>,
}

/// Reads the lab database at `path`, `None` if it is not a lab's.
pub fn read(path: &Path) -> Result<Option<LabRuns>, ReportError> {
    let db_error = |e: lida_lab::LabDbError| ReportError::Lab(path.to_owned(), e.to_string());
    let Some((file, text, outcomes)) = lida_lab::db::read(path).map_err(db_error)? else {
        return Ok(None);
    };
    let invalid = |e: lida_config::ConfigError| {
        ReportError::Lab(path.to_owned(), format!("its task file: {e}"))
    };
    let plan =
        Plan::new(LabFile::parse(Path::new(&file), text).map_err(invalid)?).map_err(invalid)?;
    if outcomes.is_empty() {
        return Err(ReportError::Empty(path.to_owned()));
    }
    let scores = lida_lab::run::primary(&outcomes, plan.task().metric().name);
    let choices = choose(&plan, &scores);
    Ok(Some(LabRuns {
        plan,
        outcomes,
        choices,
    }))
}

/// The held-out values of `name` in the cell (policy, setting, condition): the runs present.
pub fn held_out(
    runs: &LabRuns,
    policy: usize,
    setting: usize,
    condition: usize,
    name: &str,
) -> Vec<f64> {
    let id = cell_id(&runs.plan.cells(), policy, setting, condition);
    (runs.plan.eval.iter())
        .filter_map(|s| runs.outcomes.get(&(id, *s)))
        .filter_map(|o| o.scores.get(name).copied())
        .collect()
}

/// A mean and IQM with intervals, or none without (finite) runs.
pub fn estimates(values: Vec<f64>, config: &Bootstrap) -> Option<[Estimate; 2]> {
    let finite: Vec<f64> = values.into_iter().filter(|v| v.is_finite()).collect();
    let sample = Sample::from_runs(finite).ok()?;
    let e = interval_estimates(&sample, &[Statistic::Mean, Statistic::Iqm], config).ok()?;
    Some([e[0], e[1]])
}

/// The analysis of `runs`.
pub fn analyse(runs: &LabRuns, options: &Options) -> LabAnalysis {
    let config = Bootstrap {
        resamples: options.resamples,
        ..Bootstrap::seeded(options.seed)
    };
    let plan = &runs.plan;
    let metric = plan.task().metric();
    let shared = format!("shared across {}", plan.file.spec.share.join(", "));
    let rows = (runs.choices.iter())
        .map(|choice| row(runs, choice, metric, &config, &shared))
        .collect();
    LabAnalysis {
        name: plan.file.spec.name.clone(),
        task: plan.task().kind().to_owned(),
        metric: metric.name.to_owned(),
        higher_is_better: metric.higher_is_better,
        conditions: plan.conditions.iter().map(|c| c.label.clone()).collect(),
        rows,
    }
}

fn row(runs: &LabRuns, choice: &Choice, metric: Metric, config: &Bootstrap, shared: &str) -> Row {
    let plan = &runs.plan;
    let p = choice.policy;
    let label = match choice.mode {
        Mode::PerCondition => plan.policies[p].label.clone(),
        Mode::Shared => format!("{} ({shared})", plan.policies[p].label),
    };
    let n = plan.conditions.len();
    let est: Vec<Option<[Estimate; 2]>> = (0..n)
        .map(|c| {
            estimates(
                held_out(runs, p, choice.settings[c], c, metric.name),
                config,
            )
        })
        .collect();
    let mut measures: BTreeMap<String, Vec<Option<f64>>> = BTreeMap::new();
    let cells = plan.cells();
    for c in 0..n {
        let id = cell_id(&cells, p, choice.settings[c], c);
        let outcomes: Vec<&Outcome> = plan
            .eval
            .iter()
            .filter_map(|s| runs.outcomes.get(&(id, *s)))
            .collect();
        let names: std::collections::BTreeSet<&String> =
            outcomes.iter().flat_map(|o| o.scores.keys()).collect();
        for name in names.into_iter().filter(|k| k.as_str() != metric.name) {
            let v: Vec<f64> = outcomes
                .iter()
                .filter_map(|o| o.scores.get(name))
                .copied()
                .filter(|v| v.is_finite())
                .collect();
            let mean = (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
            measures
                .entry(name.clone())
                .or_insert_with(|| vec![None; n])[c] = mean;
        }
    }
    let failed = (0..n)
        .map(|c| {
            let id = cell_id(&cells, p, choice.settings[c], c);
            plan.eval
                .iter()
                .filter(|s| {
                    runs.outcomes
                        .get(&(id, **s))
                        .is_some_and(|o| o.failed.is_some())
                })
                .count()
        })
        .collect();
    Row {
        label,
        policy: p,
        mode: choice.mode,
        chosen: (0..n)
            .map(|c| crate::glossary::round_setting(&plan.setting_label(p, choice.settings[c])))
            .collect(),
        mean: est.iter().map(|e| e.map(|e| e[0])).collect(),
        iqm: est.iter().map(|e| e.map(|e| e[1])).collect(),
        failed,
        measures,
    }
}

fn est(e: &Option<Estimate>) -> String {
    e.map_or_else(
        || "–".into(),
        |e| format!("{:.4} [{:.4}, {:.4}]", e.point, e.ci.low, e.ci.high),
    )
}

/// `report.md` of a lab.
pub fn render(
    a: &LabAnalysis,
    runs: &LabRuns,
    figures: &[PathBuf],
    options: &Options,
    dir: &Path,
) -> String {
    let plan = &runs.plan;
    let mut md = format!("# Lab report: `{}` ({})\n\n", a.name, a.task);
    let better = if a.higher_is_better {
        "higher"
    } else {
        "lower"
    };
    let seeds = |s: &[u64]| {
        format!(
            "{} seeds ({}–{})",
            s.len(),
            s.first().unwrap_or(&0),
            s.last().unwrap_or(&0)
        )
    };
    let _ = writeln!(
        md,
        "Made by `lida report` from `results.sqlite` (task file `{}`). Protocol (Patterson et al. \
         2024): every policy ran its grid of {} settings on the tuning {}; its setting was chosen \
         there by the mean {} ({better} is better), per condition and, where marked, one setting \
         shared across conditions; the tables give the chosen settings on the held-out {}. \
         Intervals: 95% stratified bootstrap ({} resamples, seed {}); IQM: the mean of the middle \
         50% of runs. A run that failed (a policy's error, a divergence) scores as no learning \
         ({}), and is counted.\n",
        plan.file.path.display(),
        plan.file.spec.budget,
        seeds(&plan.tune),
        a.metric,
        seeds(&plan.eval),
        options.resamples,
        options.seed,
        plan.task().metric().no_learning
    );
    let fewest = [plan.eval.len(), plan.tune.len()]
        .into_iter()
        .min()
        .unwrap_or(0);
    crate::glossary::few_seeds(&mut md, fewest);
    tables(&mut md, a);
    measures(&mut md, a);
    md.push('\n');
    let names: std::collections::BTreeSet<&String> =
        a.rows.iter().flat_map(|r| r.measures.keys()).collect();
    let mut named: Vec<&String> = names.into_iter().collect();
    named.insert(0, &a.metric);
    crate::glossary::lab_statistics(&mut md, &named);
    md.push_str("## Figures\n\n");
    for f in figures {
        let shown = f.strip_prefix(dir).unwrap_or(f);
        let _ = writeln!(md, "![{}]({})\n", shown.display(), shown.display());
    }
    md
}

/// The held-out mean and IQM tables and the chosen settings.
fn tables(md: &mut String, a: &LabAnalysis) {
    let head = |md: &mut String, title: &str| {
        let _ = writeln!(
            md,
            "## {title}\n\n| policy | {} |\n|---|{}",
            a.conditions.join(" | "),
            "---|".repeat(a.conditions.len())
        );
    };
    head(md, &format!("Held-out {}: mean [95% CI]", a.metric));
    for r in &a.rows {
        let cells: Vec<String> = (r.mean.iter().zip(&r.failed))
            .map(|(e, f)| {
                if *f > 0 {
                    format!("{} ({f} failed)", est(e))
                } else {
                    est(e)
                }
            })
            .collect();
        let _ = writeln!(md, "| {} | {} |", r.label, cells.join(" | "));
    }
    md.push('\n');
    head(md, &format!("Held-out {}: IQM [95% CI]", a.metric));
    for r in &a.rows {
        let _ = writeln!(
            md,
            "| {} | {} |",
            r.label,
            r.iqm.iter().map(est).collect::<Vec<_>>().join(" | ")
        );
    }
    md.push('\n');
    head(md, "Chosen settings (on the tuning seeds)");
    for r in &a.rows {
        let _ = writeln!(
            md,
            "| {} | {} |",
            r.label,
            r.chosen
                .iter()
                .map(|s| if s.is_empty() { "(none)" } else { s.as_str() })
                .collect::<Vec<_>>()
                .join(" | ")
        );
    }
}

fn measures(md: &mut String, a: &LabAnalysis) {
    let names: std::collections::BTreeSet<&String> =
        a.rows.iter().flat_map(|r| r.measures.keys()).collect();
    for name in names {
        let _ = writeln!(
            md,
            "\n## Held-out {name} (mean over seeds)\n\n| policy | {} |\n|---|{}",
            a.conditions.join(" | "),
            "---|".repeat(a.conditions.len())
        );
        for r in &a.rows {
            let Some(v) = r.measures.get(name) else {
                continue;
            };
            let v: Vec<String> = v
                .iter()
                .map(|x| x.map_or_else(|| "–".into(), |x| format!("{x:.4}")))
                .collect();
            let _ = writeln!(md, "| {} | {} |", r.label, v.join(" | "));
        }
    }
}

/// Writes `dir/report.md`, `dir/report.json` and `dir/figures/` of the lab database in `dir`.
pub fn report(
    dir: &Path,
    runs: &LabRuns,
    options: &Options,
) -> Result<(LabAnalysis, PathBuf, Vec<PathBuf>), ReportError> {
    let analysis = analyse(runs, options);
    let figures_dir = dir.join("figures");
    std::fs::create_dir_all(&figures_dir)
        .map_err(|e| ReportError::Write(figures_dir.clone(), e))?;
    let figures = crate::lab_figures::draw_all(runs, &analysis, options, &figures_dir)?;
    let markdown = dir.join("report.md");
    let text = render(&analysis, runs, &figures, options, dir);
    std::fs::write(&markdown, text).map_err(|e| ReportError::Write(markdown.clone(), e))?;
    let json = dir.join("report.json");
    let numbers = serde_json::to_string_pretty(&analysis).unwrap_or_default();
    std::fs::write(&json, numbers).map_err(|e| ReportError::Write(json.clone(), e))?;
    Ok((analysis, markdown, figures))
}
