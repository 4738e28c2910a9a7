//! Result aggregation and output writers of `lida experiment`.
//!
//! This crate does not run simulations. The caller runs every condition ×
//! seed of the box-pushing experiment (paper section 4), hands the per-run
//! results ([`RunRecord`]) grouped by condition ([`ConditionResult`]) to
//! [`write_outputs`], and prints [`render_table`] of the returned
//! [`Summary`]. The files written are listed in [`OUTPUT_FILES`]:
//!
//! - `table1.md`, `table1.csv` — the paper's Table 1 (summed box distance
//!   over the trials, mean across seeds with a 95 % Student-t interval) next
//!   to the paper's values, plus the pusher's final average reward;
//! - `figure5.png`, `figure5.svg` — the paper's Fig. 5, the pusher's average
//!   reward so far against the completed proportion of all steps;
//! - `runs.csv` — one row per condition × seed;
//! - `summary.json` — [`Summary`] as pretty JSON.
//!
//! Modules: [`stats`] (mean and confidence interval), [`table`] (Table 1
//! and the summary), `figure` (Fig. 5) and `files` (the file writers).

pub mod figure;
mod files;
pub mod stats;
pub mod table;

use serde::{Deserialize, Serialize};
use std::path::PathBuf;

pub use files::{OUTPUT_FILES, write_outputs};
pub use stats::{MeanCi, mean_ci95, mean_curve};
pub use table::{
    ConditionSummary, PAPER_TABLE1, Summary, paper_table1_distance, render_table, summarize,
};

/// Protocol of an experiment (goes into summary.json "protocol").
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Protocol {
    /// Name or path of the world the runs were simulated in.
    pub world: String,
    /// Consecutive trials per run (the paper: 10).
    pub trials: u32,
    /// Simulation steps per trial (the paper: 500).
    pub steps_per_trial: u32,
    /// Number of seeds run per condition.
    pub seeds: u32,
    /// Seed of the first run; the others follow consecutively.
    pub first_seed: u64,
    /// The pusher's average reward is sampled every this many steps (the
    /// paper: 50).
    pub sample_every: u32,
    /// Discount factor of the learners, when one was set for the experiment.
    pub gamma: Option<f64>,
    /// Exploration rate of the learners, when one was set for the experiment.
    pub epsilon: Option<f64>,
}

impl Protocol {
    /// Steps of one run over all its trials: `trials × steps_per_trial`.
    pub fn total_steps(&self) -> u64 {
        u64::from(self.trials) * u64::from(self.steps_per_trial)
    }
}

/// One run = one condition × one seed.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct RunRecord {
    /// Condition name, e.g. `dynamic`, `handcoded`, `constant_0.5`, `random`.
    pub condition: String,
    /// Seed of this run.
    pub seed: u64,
    /// Per trial, the boxes' summed travelled distance (m).
    pub trial_box_distance_m: Vec<f64>,
    /// Per trial, the boxes' summed net displacement (m).
    pub trial_box_displacement_m: Vec<f64>,
    /// The pusher's average reward so far (sum of its rewards / steps run),
    /// sampled every `sample_every` steps over all trials: 100 points for
    /// 10 × 500 steps with `sample_every` 50.
    pub pusher_reward_curve: Vec<f64>,
    /// Sum of all rewards the pusher obtained over the run.
    pub pusher_reward_sum: f64,
    /// Steps run over all trials.
    pub steps_run: u64,
    /// Number of reward updates made by the learners.
    pub reward_updates: u64,
    /// Number of global-workspace broadcasts.
    pub broadcasts: u64,
}

impl RunRecord {
    /// The boxes' travelled distance summed over all trials (m): the number
    /// the paper's Table 1 reports per condition.
    pub fn total_box_distance_m(&self) -> f64 {
        self.trial_box_distance_m.iter().sum()
    }

    /// The boxes' net displacement summed over all trials (m).
    pub fn total_box_displacement_m(&self) -> f64 {
        self.trial_box_displacement_m.iter().sum()
    }

    /// The pusher's average reward at the end of the run:
    /// `pusher_reward_sum / steps_run`, 0 if no steps were run.
    pub fn pusher_avg_reward_final(&self) -> f64 {
        if self.steps_run == 0 {
            0.0
        } else {
            // Step counts are far below 2^53, so the conversion is exact.
            self.pusher_reward_sum / self.steps_run as f64
        }
    }
}

/// All runs (one per seed) of one condition.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ConditionResult {
    /// Condition name; [`paper_table1_distance`] knows the paper's six.
    pub name: String,
    /// The condition's runs, one per seed, in seed order.
    pub runs: Vec<RunRecord>,
}

/// Everything that can go wrong while aggregating or writing the outputs.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    /// A mean was asked of no values.
    #[error("no values to take the mean of")]
    EmptySample,
    /// A value was NaN or infinite.
    #[error("value #{index} is not finite ({value})")]
    NonFinite {
        /// Position of the value in its sample.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// The statistics of finite values overflowed `f64`.
    #[error("the statistics of these values overflow f64")]
    Overflow,
    /// A condition has no runs, so nothing can be said about it.
    #[error("condition `{condition}` has no runs")]
    NoRuns {
        /// The condition's name.
        condition: String,
    },
    /// A run's per-trial vector does not have one entry per trial.
    #[error(
        "condition `{condition}`, seed {seed}: `{field}` has {found} entries, the protocol has {expected} trials"
    )]
    TrialCountMismatch {
        /// The run's condition.
        condition: String,
        /// The run's seed.
        seed: u64,
        /// Which vector (`trial_box_distance_m` or `trial_box_displacement_m`).
        field: &'static str,
        /// `protocol.trials`.
        expected: usize,
        /// The vector's length.
        found: usize,
    },
    /// Runs of one condition have reward curves of different lengths.
    #[error(
        "condition `{condition}`: the reward curve of seed {seed} has {found} points, that of seed {first_seed} has {expected}"
    )]
    CurveLengthMismatch {
        /// The runs' condition.
        condition: String,
        /// Seed of the first run, whose length is expected.
        first_seed: u64,
        /// Length of the first run's curve.
        expected: usize,
        /// Seed of the run that differs.
        seed: u64,
        /// Length of its curve.
        found: usize,
    },
    /// The protocol cannot place the reward samples on the x axis.
    #[error("invalid protocol: {0}")]
    InvalidProtocol(String),
    /// An error with the place it happened.
    #[error("{context}: {source}")]
    Context {
        /// What was being computed, e.g. "condition `dynamic`, box distance".
        context: String,
        /// The underlying error.
        #[source]
        source: Box<ExperimentError>,
    },
    /// The embedded font could not be registered with plotters.
    #[error("cannot register the embedded DejaVu Sans font with plotters")]
    Font,
    /// Plotting a figure failed.
    #[error("cannot draw {}: {message}", path.display())]
    Plot {
        /// The figure file.
        path: PathBuf,
        /// plotters' description of the failure.
        message: String,
    },
    /// Reading or writing a file or directory failed.
    #[error("cannot write {}: {source}", path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// Writing a CSV file failed.
    #[error("cannot write {}: {source}", path.display())]
    Csv {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: csv::Error,
    },
    /// Serialising summary.json failed.
    #[error("cannot serialise {}: {source}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: serde_json::Error,
    },
}

impl ExperimentError {
    /// Wraps `self` with a description of what was being computed.
    pub fn context(self, context: impl Into<String>) -> Self {
        ExperimentError::Context {
            context: context.into(),
            source: Box::new(self),
        }
    }
}

#[cfg(test)]
pub(crate) mod test_support {
    //! Synthetic records shared by the unit tests.

    use super::*;

    /// A protocol of 2 trials × 10 steps sampled every 5 steps (4 points).
    pub fn protocol() -> Protocol {
        Protocol {
            world: "worlds/box_pushing.toml".into(),
            trials: 2,
            steps_per_trial: 10,
            seeds: 3,
            first_seed: 7,
            sample_every: 5,
            gamma: Some(0.9),
            epsilon: None,
        }
    }

    /// A run whose numbers depend on `seed` and `scale`.
    pub fn run(condition: &str, seed: u64, scale: f64) -> RunRecord {
        let s = seed as f64;
        RunRecord {
            condition: condition.into(),
            seed,
            trial_box_distance_m: vec![scale * (0.1 + 0.01 * s), scale * 0.2],
            trial_box_displacement_m: vec![scale * 0.05, scale * 0.1 + 0.001 * s],
            pusher_reward_curve: vec![0.1 * s, 0.2, 0.3 * scale, 0.25 + 0.01 * s],
            pusher_reward_sum: 5.0 * scale + s,
            steps_run: 20,
            reward_updates: 40 + seed,
            broadcasts: 19,
        }
    }

    /// Two conditions of three seeds each.
    pub fn conditions() -> Vec<ConditionResult> {
        ["dynamic", "my_condition"]
            .iter()
            .enumerate()
            .map(|(k, name)| ConditionResult {
                name: (*name).into(),
                runs: (7..10)
                    .map(|seed| run(name, seed, 1.0 + k as f64))
                    .collect(),
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_record_totals() {
        let r = test_support::run("x", 10, 1.0);
        assert!((r.total_box_distance_m() - 0.4).abs() < 1e-12);
        assert!((r.total_box_displacement_m() - 0.16).abs() < 1e-12);
        assert!((r.pusher_avg_reward_final() - 15.0 / 20.0).abs() < 1e-12);
        let none = RunRecord { steps_run: 0, ..r };
        assert_eq!(none.pusher_avg_reward_final(), 0.0);
    }

    #[test]
    fn errors_name_their_file() {
        let e = ExperimentError::Io {
            path: PathBuf::from("/x/table1.md"),
            source: std::io::Error::other("boom"),
        };
        assert!(e.to_string().contains("/x/table1.md"), "{e}");
        let c = ExperimentError::EmptySample.context("condition `a`");
        assert_eq!(
            c.to_string(),
            "condition `a`: no values to take the mean of"
        );
    }
}
