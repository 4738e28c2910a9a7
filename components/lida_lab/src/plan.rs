//! A task file made into a plan: its conditions, every policy's grid of settings (checked
//! against the tuning budget), and the cells (policy × setting × condition) in a fixed order,
//! so that a cell's number means the same in every run of the same file.

use crate::spec::{LabFile, PolicyEntry, Values};
use crate::tasks::{Condition, TaskSpec};
use lida_config::ConfigError;
use lida_core::config::LearningRateConfig;
use lida_sms::PolicyRegistry;
use std::collections::BTreeMap;

/// One policy's grid.
#[derive(Clone, Debug)]
pub struct PolicyPlan {
    /// Its label in tables.
    pub label: String,
    /// Its entry in the task file.
    pub entry: PolicyEntry,
    /// The parameter of its sensitivity curve (none without a grid).
    pub main: Option<String>,
    /// Its settings: the tuned parameters' values, in grid order.
    pub settings: Vec<BTreeMap<String, f64>>,
    /// The script's text (`policy = "script"`), once [`Plan::validate`] has read it.
    pub script_source: Option<String>,
    /// Byte offset of its entry in the task file.
    pub offset: usize,
}

/// One cell: a policy at one setting in one condition.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Cell {
    /// Its number.
    pub id: u32,
    /// Index of the policy.
    pub policy: usize,
    /// Index of the setting within the policy's grid.
    pub setting: usize,
    /// Index of the condition.
    pub condition: usize,
}

/// A task file's plan.
#[derive(Clone, Debug)]
pub struct Plan {
    /// The file.
    pub file: LabFile,
    /// The task's conditions.
    pub conditions: Vec<Condition>,
    /// The policies with their grids.
    pub policies: Vec<PolicyPlan>,
    /// The tuning seeds.
    pub tune: Vec<u64>,
    /// The held-out seeds.
    pub eval: Vec<u64>,
}

impl Plan {
    /// The plan of `file`: task parameters, seeds, grids and budget checked; errors name the
    /// file's line and field. Policies are built by [`Plan::validate`].
    pub fn new(file: LabFile) -> Result<Self, ConfigError> {
        let spec = &file.spec;
        spec.task.validate().map_err(|(field, m)| {
            let key = field.strip_prefix("task.").unwrap_or(&field);
            file.error_about(key, &field, m)
        })?;
        let (tune, eval) = (spec.tune_seeds.list(), spec.eval_seeds.list());
        let mut all: Vec<u64> = tune.iter().chain(&eval).copied().collect();
        all.sort_unstable();
        all.dedup();
        if tune.is_empty() || eval.is_empty() || all.len() != tune.len() + eval.len() {
            let m = "the tuning and held-out seeds must be distinct, at least one each";
            return Err(file.error_about("eval_seeds", "eval_seeds", m));
        }
        if all.iter().any(|&s| s > i64::MAX as u64) {
            return Err(file.error_about("tune_seeds", "tune_seeds", "seeds must be below 2^63"));
        }
        if spec.budget == 0 {
            return Err(file.error_about("budget", "budget", "must be at least 1"));
        }
        let conditions = spec.task.conditions();
        for name in &spec.share {
            if !conditions[0].values.contains_key(name) {
                let known: Vec<&str> = conditions[0].values.keys().map(String::as_str).collect();
                let m = format!(
                    "`{name}` is no condition parameter of this task (it has: {})",
                    known.join(", ")
                );
                return Err(file.error_about("share", "share", m));
            }
        }
        let policies = (spec.policies.iter())
            .map(|p| policy_plan(&file, p.get_ref(), p.span().start, spec.budget))
            .collect::<Result<Vec<_>, _>>()?;
        let mut labels: Vec<&str> = policies.iter().map(|p| p.label.as_str()).collect();
        labels.sort_unstable();
        if let Some(w) = labels.windows(2).find(|w| w[0] == w[1]) {
            return Err(file.error_about(
                "[[policy]]",
                "label",
                format!("two policies are labelled `{}`", w[0]),
            ));
        }
        Ok(Self {
            conditions,
            policies,
            tune,
            eval,
            file,
        })
    }

    /// Reads the scripts and builds every setting of every policy with `registry`, as an
    /// agent file's policy would be built: the first error names the entry's line and field.
    pub fn validate(&mut self, registry: &PolicyRegistry) -> Result<(), ConfigError> {
        for k in 0..self.policies.len() {
            let p = &self.policies[k];
            let at = |field: &str, m: String| self.file.error_at(p.offset, field, m);
            if let Some(script) = &p.entry.script {
                let path = self.file.dir().join(script);
                let text = std::fs::read_to_string(&path)
                    .map_err(|e| at("script", format!("cannot read {}: {e}", path.display())))?;
                self.policies[k].script_source = Some(text);
            }
            let p = &self.policies[k];
            for s in 0..p.settings.len() {
                registry.build(&self.config(k, s)).map_err(|e| {
                    self.file.error_at(
                        p.offset,
                        &e.path,
                        format!("policy `{}`: {}", p.label, e.message),
                    )
                })?;
            }
        }
        Ok(())
    }

    /// The learning-rate config of policy `policy` at setting `setting`.
    pub fn config(&self, policy: usize, setting: usize) -> LearningRateConfig {
        let p = &self.policies[policy];
        let mut params = p.entry.params.clone();
        params.extend(p.settings[setting].clone());
        LearningRateConfig {
            scope: p.entry.scope,
            params,
            script: p.entry.script.clone(),
            max_operations: p.entry.max_operations,
            script_source: p.script_source.clone(),
            ..LearningRateConfig::named(&p.entry.policy)
        }
    }

    /// Every cell, policy after policy, each's settings in grid order, each in every condition.
    pub fn cells(&self) -> Vec<Cell> {
        let mut out = Vec::new();
        for (policy, p) in self.policies.iter().enumerate() {
            for setting in 0..p.settings.len() {
                for condition in 0..self.conditions.len() {
                    let id = out.len() as u32;
                    out.push(Cell {
                        id,
                        policy,
                        setting,
                        condition,
                    });
                }
            }
        }
        out
    }

    /// The task.
    pub fn task(&self) -> &TaskSpec {
        &self.file.spec.task
    }

    /// The setting's tuned values, `k=v` joined by spaces (empty without a grid).
    pub fn setting_label(&self, policy: usize, setting: usize) -> String {
        let values = &self.policies[policy].settings[setting];
        values
            .iter()
            .map(|(k, v)| format!("{k}={v}"))
            .collect::<Vec<_>>()
            .join(" ")
    }

    /// A cell's label: policy, setting, condition.
    pub fn cell_label(&self, cell: &Cell) -> String {
        let setting = self.setting_label(cell.policy, cell.setting);
        let p = &self.policies[cell.policy].label;
        let c = &self.conditions[cell.condition].label;
        if setting.is_empty() {
            format!("{p} | {c}")
        } else {
            format!("{p} {setting} | {c}")
        }
    }
}

/// A policy entry's grid, its size checked against the budget.
fn policy_plan(
    file: &LabFile,
    entry: &PolicyEntry,
    offset: usize,
    budget: usize,
) -> Result<PolicyPlan, ConfigError> {
    let at = |field: &str, m: String| file.error_at(offset, field, m);
    let label = entry.label().to_owned();
    let open: Vec<&String> = entry
        .grid
        .iter()
        .filter(|(_, v)| v.count().is_none())
        .map(|(k, _)| k)
        .collect();
    if open.len() > 1 {
        return Err(at(
            "grid",
            format!("`{label}`: only one parameter may leave its count to the budget"),
        ));
    }
    let fixed: usize = entry.grid.values().filter_map(Values::count).product();
    let fill = budget / fixed.max(1);
    let mut axes: Vec<(String, Vec<f64>)> = Vec::new();
    for (name, values) in &entry.grid {
        let v = values.values(fill);
        check_values(name, values, &v)
            .map_err(|m| at(&format!("grid.{name}"), format!("`{label}`: {m}")))?;
        axes.push((name.clone(), v));
    }
    let size: usize = axes.iter().map(|(_, v)| v.len()).product();
    if !entry.grid.is_empty() && size != budget {
        let m = format!(
            "`{label}`: its grid has {size} settings, the budget is {budget}: every policy gets the same"
        );
        return Err(at("grid", m));
    }
    let main = match &entry.main {
        Some(m) if !entry.grid.contains_key(m) => {
            return Err(at("main", format!("`{label}`: `{m}` is not in its grid")));
        }
        Some(m) => Some(m.clone()),
        None => entry.grid.keys().next().cloned(),
    };
    Ok(PolicyPlan {
        label,
        entry: entry.clone(),
        main,
        settings: product(&axes),
        script_source: None,
        offset,
    })
}

fn check_values(name: &str, spec: &Values, values: &[f64]) -> Result<(), String> {
    if values.is_empty() || spec.count() == Some(0) {
        return Err(format!("`{name}` has no values"));
    }
    if values.iter().any(|v| !v.is_finite()) {
        return Err(format!("`{name}` has a value that is not a finite number"));
    }
    if let Values::Log { log: [lo, hi], .. } = spec
        && !(*lo > 0.0 && *hi > 0.0)
    {
        return Err(format!("`{name}`: a log grid needs ends > 0"));
    }
    Ok(())
}

/// Every combination of the axes' values, the last axis fastest.
fn product(axes: &[(String, Vec<f64>)]) -> Vec<BTreeMap<String, f64>> {
    let mut out = vec![BTreeMap::new()];
    for (name, values) in axes {
        out = out
            .into_iter()
            .flat_map(|base| {
                values.iter().map(move |v| {
                    let mut m = base.clone();
                    m.insert(name.clone(), *v);
                    m
                })
            })
            .collect();
    }
    out
}
