//! The accounting of a run, fed one cycle at a time. Both placements use it — in process and
//! in the distributed environment node — so their reports cannot drift apart.

use crate::driver::Outcome;
use crate::run::{RunReport, TrialReport};
use lida_core::Stamp;
use lida_environment::TrialMetrics;
use std::collections::BTreeMap;

/// Builds a [`RunReport`] from the cycles of a run, in order. Its state serializes (exactly:
/// floats round-trip) for checkpoints.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ReportBuilder {
    report: RunReport,
    tracked: usize,
    sample_every: u64,
    last_sample: u64,
    pending: bool,
    trial_reward: f64,
    trial_steps: u32,
}

impl ReportBuilder {
    /// Tracks the FSM at index `tracked`, sampling its average reward every `sample_every`
    /// steps (at least 1).
    pub fn new(tracked: usize, sample_every: u32, trials: u32) -> Self {
        Self {
            report: RunReport {
                trials: Vec::with_capacity(trials as usize),
                tracked_reward_curve: Vec::new(),
                tracked_reward_sum: 0.0,
                steps_run: 0,
                reward_updates: 0,
                broadcasts: 0,
                missed_updates: 0,
                dropped_messages: 0,
                codelet_wins: BTreeMap::new(),
                param_changes: Vec::new(),
            },
            tracked,
            sample_every: u64::from(sample_every.max(1)),
            last_sample: 0,
            pending: false,
            trial_reward: 0.0,
            trial_steps: 0,
        }
    }

    /// Counts the broadcasts each of `codelets` wins (none: no count, as for the paper's one
    /// codelet).
    pub fn count_wins(&mut self, codelets: &[String]) {
        self.report.codelet_wins = codelets.iter().map(|c| (c.clone(), 0)).collect();
    }

    /// A trial starts: no command is pending.
    pub fn start_trial(&mut self) {
        self.pending = false;
        self.trial_reward = 0.0;
        self.trial_steps = 0;
    }

    /// The cycle `stamp` happened: whether it broadcast (and whose coalition won), the reward
    /// it cued, whether a command was executed.
    pub fn cycle(&mut self, stamp: &Stamp, outcome: &Outcome<'_>) {
        let (broadcast, reward) = (outcome.broadcast, outcome.reward);
        let commanded = outcome.command.is_some();
        let r = &mut self.report;
        r.broadcasts += u64::from(broadcast);
        if let Some(wins) = outcome.codelet.and_then(|c| r.codelet_wins.get_mut(c)) {
            *wins += 1;
        }
        if self.pending && !broadcast {
            r.missed_updates += 1;
        }
        if let Some(event) = reward {
            r.reward_updates += u64::from(event.update.is_some());
            if event.fsm == self.tracked {
                self.trial_reward += event.reward;
                r.tracked_reward_sum += event.reward;
            }
        }
        if r.steps_run > self.last_sample && r.steps_run.is_multiple_of(self.sample_every) {
            self.last_sample = r.steps_run;
            r.tracked_reward_curve
                .push(r.tracked_reward_sum / r.steps_run as f64);
        }
        self.pending = commanded;
        if !stamp.closing {
            r.steps_run += 1;
            self.trial_steps += 1;
        }
    }

    /// The trial ended with these world metrics; returns its report.
    pub fn end_trial(&mut self, trial: u32, metrics: TrialMetrics) -> &TrialReport {
        self.report.trials.push(TrialReport {
            trial,
            metrics,
            tracked_reward_sum: self.trial_reward,
            steps: self.trial_steps,
        });
        let last = self.report.trials.len() - 1;
        &self.report.trials[last]
    }

    /// The report so far, borrowed.
    pub fn report(&self) -> &RunReport {
        &self.report
    }

    /// The report so far.
    pub fn finish(self) -> RunReport {
        self.report
    }
}
