//! The canonical tasks a memory of errors, or a step-size rule, was made for: each a plain
//! simulation that asks a [`Learner`](crate::learner::Learner) for every learning rate.
//!
//! - [`herzfeld`]: Herzfeld et al. (2014)'s z-switching perturbation.
//! - [`bandit`]: Sutton & Barto's drifting 10-armed bandit (Exercise 2.5).
//! - [`tracking`]: Sutton (1992)'s 20-input tracking task (IDBD, Experiment 1).
//!
//! Every random draw comes from a stream derived from (seed, task stream), none from the
//! policy: the same seed gives every policy the same world (common random numbers).

pub mod bandit;
pub mod herzfeld;
pub mod tracking;

use crate::learner::MakePolicy;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The task of a task file and its parameters (`[task] kind = "..."`).
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum TaskSpec {
    /// Herzfeld's z-switching task.
    Herzfeld(herzfeld::HerzfeldSpec),
    /// The drifting bandit.
    Bandit(bandit::BanditSpec),
    /// Sutton 1992's tracking task.
    Tracking(tracking::TrackingSpec),
}

/// One condition of a task (a z and a σ, say): its label and its values by name.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Condition {
    /// `z=0.9 σ=0`, ...
    pub label: String,
    /// The condition's parameters by name (`z`, `noise_sd`, ...).
    pub values: BTreeMap<String, f64>,
}

/// How a task is scored.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Metric {
    /// The score's name among the outcome's scores.
    pub name: &'static str,
    /// Whether more is better.
    pub higher_is_better: bool,
    /// The score of a learner that learns nothing (what a failed or diverged run counts as).
    pub no_learning: f64,
}

/// What one run gave.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    /// Scores and measures by name (the primary metric among them).
    pub scores: BTreeMap<String, f64>,
    /// Curves by name (`beta`: mean β per bin of updates).
    pub curves: BTreeMap<String, Vec<f64>>,
    /// Why the run stopped early (a policy's error, a diverged estimate): then the primary
    /// score is the no-learning score.
    pub failed: Option<String>,
}

impl TaskSpec {
    /// The task's name.
    pub fn kind(&self) -> &'static str {
        match self {
            TaskSpec::Herzfeld(_) => "herzfeld",
            TaskSpec::Bandit(_) => "bandit",
            TaskSpec::Tracking(_) => "tracking",
        }
    }

    /// Checks the parameters: a message naming the field (under `task.`) if one is wrong.
    pub fn validate(&self) -> Result<(), (String, String)> {
        match self {
            TaskSpec::Herzfeld(s) => s.validate(),
            TaskSpec::Bandit(s) => s.validate(),
            TaskSpec::Tracking(s) => s.validate(),
        }
    }

    /// Its conditions, in order.
    pub fn conditions(&self) -> Vec<Condition> {
        match self {
            TaskSpec::Herzfeld(s) => s.conditions(),
            TaskSpec::Bandit(s) => s.conditions(),
            TaskSpec::Tracking(_) => vec![Condition {
                label: "tracking".into(),
                values: BTreeMap::new(),
            }],
        }
    }

    /// Its primary score.
    pub fn metric(&self) -> Metric {
        match self {
            TaskSpec::Herzfeld(_) => herzfeld::METRIC,
            TaskSpec::Bandit(_) => bandit::METRIC,
            TaskSpec::Tracking(_) => tracking::METRIC,
        }
    }

    /// Its updates per run (the `trials` column of the results).
    pub fn length(&self) -> u32 {
        match self {
            TaskSpec::Herzfeld(s) => s.trials,
            TaskSpec::Bandit(s) => s.steps,
            TaskSpec::Tracking(s) => s.burn_in + s.measure,
        }
    }

    /// One run of `condition` with seed `seed`, each learner's policy from `make`.
    pub fn run(&self, condition: &Condition, make: MakePolicy<'_>, seed: u64) -> Outcome {
        let mut outcome = match self {
            TaskSpec::Herzfeld(s) => s.run(condition, make, seed),
            TaskSpec::Bandit(s) => s.run(condition, make, seed),
            TaskSpec::Tracking(s) => s.run(make, seed),
        };
        if outcome.failed.is_some() {
            let metric = self.metric();
            outcome
                .scores
                .insert(metric.name.into(), metric.no_learning);
        }
        outcome
    }
}

/// Mean of each of `bins` consecutive, equal slices of `values` (the last takes the rest).
pub fn binned(values: &[f64], bins: usize) -> Vec<f64> {
    let size = (values.len() / bins.max(1)).max(1);
    values
        .chunks(size)
        .take(bins)
        .enumerate()
        .map(|(k, chunk)| {
            let chunk = if k + 1 == bins {
                &values[k * size..]
            } else {
                chunk
            };
            chunk.iter().sum::<f64>() / chunk.len() as f64
        })
        .collect()
}

/// A stream of its own for `what` in the run seeded `seed`.
pub(crate) fn stream(seed: u64, what: &str) -> rand_chacha::ChaCha8Rng {
    use rand::SeedableRng;
    rand_chacha::ChaCha8Rng::seed_from_u64(lida_core::derive_seed(seed, what, 0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_average_equal_slices() {
        assert_eq!(binned(&[1.0, 3.0, 5.0, 7.0, 9.0], 2), [2.0, 7.0]);
        assert_eq!(binned(&[1.0, 2.0], 4), [1.0, 2.0]);
    }
}
