//! The task file as written (`lida lab TASK.toml`): the task and its conditions, the seeds of
//! the two phases, the tuning budget, and one `[[policy]]` entry per policy with the grid of
//! its parameters. Every entry keeps its byte span, so errors name the file's line.

use crate::tasks::TaskSpec;
use lida_config::LocatedFile;
use serde::Deserialize;
use std::collections::BTreeMap;

use toml::Spanned;

/// A task file, parsed.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LabSpec {
    /// The experiment's name (the default output directory is `out/lab/<name>`).
    pub name: String,
    /// The task and its parameters: `[task] kind = "herzfeld" | "bandit" | "tracking"`.
    pub task: TaskSpec,
    /// Settings every policy tries on the tuning seeds (a policy without parameters: one).
    pub budget: usize,
    /// Seeds the settings are chosen on (Patterson et al. 2024: 0–29).
    pub tune_seeds: Seeds,
    /// Fresh seeds the chosen settings are reported on (30–59).
    pub eval_seeds: Seeds,
    /// Condition parameters a shared setting is chosen across (e.g. `["z"]`: one setting for
    /// every z, chosen per value of the others). Empty: no shared choice.
    #[serde(default)]
    pub share: Vec<String>,
    /// The policies.
    #[serde(rename = "policy")]
    pub policies: Vec<Spanned<PolicyEntry>>,
}

/// The seeds, written as in a sweep file: a list, or `{ from, count }`.
pub use lida_sweep::spec::Seeds;

/// One policy and the grid it is tuned over.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PolicyEntry {
    /// Its label in tables (default: the policy's name).
    #[serde(default)]
    pub label: Option<String>,
    /// The registered policy (`constant`, `dynamic`, `script`, `remote`, ...).
    pub policy: String,
    /// `fsm` or `entry`, for the policies with a scoped memory.
    #[serde(default)]
    pub scope: Option<lida_core::config::Scope>,
    /// Parameters held fixed (a flag as `true`/`false`, read as 1 and 0).
    #[serde(
        default,
        deserialize_with = "lida_core::config::agent::numbers_or_flags"
    )]
    pub params: BTreeMap<String, f64>,
    /// `policy = "script"`: the Rhai file, relative to the task file.
    #[serde(default)]
    pub script: Option<String>,
    /// `policy = "script"`: the most operations one call may take.
    #[serde(default)]
    pub max_operations: Option<u64>,
    /// The parameter whose sensitivity curve is drawn (default: the first of `grid`).
    #[serde(default)]
    pub main: Option<String>,
    /// The tuned parameters and their values; the grid is their product.
    #[serde(default)]
    pub grid: BTreeMap<String, Values>,
}

impl PolicyEntry {
    /// The label in tables.
    pub fn label(&self) -> &str {
        self.label.as_deref().unwrap_or(&self.policy)
    }
}

/// A tuned parameter's values.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(untagged, deny_unknown_fields)]
pub enum Values {
    /// The values themselves.
    List(Vec<f64>),
    /// `count` values spaced evenly in log₁₀ from `log[0]` to `log[1]`; without `count`, the
    /// budget divided by the product of the other parameters' counts.
    Log {
        /// The first and last value (both > 0).
        log: [f64; 2],
        /// How many.
        #[serde(default)]
        count: Option<usize>,
    },
    /// `count` values spaced evenly from `linear[0]` to `linear[1]`.
    Linear {
        /// The first and last value.
        linear: [f64; 2],
        /// How many (as for `log`).
        #[serde(default)]
        count: Option<usize>,
    },
}

impl Values {
    /// How many values, if fixed by the entry itself.
    pub fn count(&self) -> Option<usize> {
        match self {
            Values::List(v) => Some(v.len()),
            Values::Log { count, .. } | Values::Linear { count, .. } => *count,
        }
    }

    /// The values, `fill` of them where the entry leaves the count open.
    pub fn values(&self, fill: usize) -> Vec<f64> {
        let spaced = |n: usize, f: &dyn Fn(f64) -> f64| -> Vec<f64> {
            if n <= 1 {
                return vec![f(0.0)];
            }
            (0..n)
                .map(|k| f(k as f64 / (n - 1) as f64))
                .map(|v| if v == 0.0 { 0.0 } else { v })
                .collect()
        };
        match self {
            Values::List(v) => v.clone(),
            Values::Log {
                log: [lo, hi],
                count,
            } => {
                let (a, b) = (lo.log10(), hi.log10());
                let n = count.unwrap_or(fill);
                let mut v = spaced(n, &|t| 10f64.powf(a + (b - a) * t));
                // The ends exactly as written (10^log10(x) need not be x).
                v[0] = *lo;
                if n > 1 {
                    v[n - 1] = *hi;
                }
                v
            }
            Values::Linear {
                linear: [lo, hi],
                count,
            } => {
                let n = count.unwrap_or(fill);
                spaced(n, &|t| lo + (hi - lo) * t)
            }
        }
    }
}

/// A task file read and parsed, with its text (stored in the results, and for error lines).
pub type LabFile = LocatedFile<LabSpec>;

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn log_and_linear_grids_space_their_values() {
        let log = Values::Log {
            log: [0.001, 1.0],
            count: None,
        };
        let v = log.values(4);
        assert_eq!(v.len(), 4);
        assert_eq!((v[0], v[3]), (0.001, 1.0));
        assert!(
            (v[1] - 0.01).abs() < 1e-15 && (v[2] - 0.1).abs() < 1e-15,
            "{v:?}"
        );
        let lin = Values::Linear {
            linear: [0.0, 1.0],
            count: Some(3),
        };
        assert_eq!(lin.values(99), [0.0, 0.5, 1.0]);
        assert_eq!(Values::List(vec![2.0]).count(), Some(1));
    }

    #[test]
    fn an_unknown_key_names_its_line() {
        let text = "name = \"t\"\nbudget = 2\ntune_seeds = [0]\neval_seeds = [1]\n\
                    task = { kind = \"herzfeld\" }\nbudgt = 3\n[[policy]]\npolicy = \"constant\"\n";
        let e = LabFile::parse(Path::new("t.toml"), text.into()).unwrap_err();
        assert_eq!(e.line, Some(6), "{e}");
        assert!(e.message.contains("budgt"), "{e}");
    }
}
