//! Running one cell for one seed in process, and what a sweep keeps of each trial beyond the
//! run report: per FSM, the mean β of its updates, its error memory (n, s) at the trial's end,
//! and the share of the trial's commands it issued; and, in a graph of several attention
//! codelets, how many of the trial's reward updates each codelet's broadcasts cued.

use lida_core::config::{AgentConfig, WorldConfig};
use lida_core::{MotorCommand, RewardEvent, RunId, Stamp};
use lida_graph::Graph;
use lida_runtime::{
    Observer, Protocol, RunControl, RunError, RunReport, TrialReport, run_graph_in_process,
    run_in_process,
};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::time::Instant;

/// One FSM in one trial.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FsmTrial {
    /// Mean learning rate of its reward updates in the trial (none without updates).
    pub mean_beta: Option<f64>,
    /// Its error memory's n as of its last update so far (none before the first).
    pub n: Option<f64>,
    /// Its error memory's s, as `n`.
    pub s: Option<f64>,
    /// The share of the trial's commands it issued (0 without commands).
    pub occupancy: f64,
}

/// Everything a run gives the results.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunOutcome {
    /// The run's report.
    pub report: RunReport,
    /// Per trial, per FSM name.
    pub fsm: Vec<BTreeMap<String, FsmTrial>>,
    /// Per trial, per competing attention codelet (a graph of several: see
    /// [`Graph::competitors`]), the reward updates its broadcasts cued; empty otherwise.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub codelets: Vec<BTreeMap<String, u64>>,
    /// The world's box names, in config order (the keys of a trial's per-box distances).
    pub boxes: Vec<String>,
    /// Wall-clock seconds the run took.
    pub elapsed_s: f64,
}

/// The protocol of one sweep run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct RunPlan {
    /// Trials.
    pub trials: u32,
    /// Steps per trial.
    pub steps: u32,
    /// Reward curve sampling interval.
    pub sample_every: u32,
}

/// Runs `agent` in `world` with `seed` under `plan`, in process, on the paper's graph.
pub fn run_one(
    agent: &AgentConfig,
    world: &WorldConfig,
    plan: RunPlan,
    cell: u32,
    seed: u64,
) -> Result<RunOutcome, RunError> {
    run_graph(agent, world, None, plan, cell, seed)
}

/// [`run_one`] on `graph` (none: the paper's, built in), counting the broadcasts and cued
/// updates of its competing codelets.
pub fn run_graph(
    agent: &AgentConfig,
    world: &WorldConfig,
    graph: Option<&Graph>,
    plan: RunPlan,
    cell: u32,
    seed: u64,
) -> Result<RunOutcome, RunError> {
    let codelets = graph.map(Graph::competitors).unwrap_or_default();
    let protocol = Protocol {
        run_id: RunId::new(format!("sweep-{cell}-{seed}")),
        seed,
        trials: plan.trials,
        steps: plan.steps,
        sample_every: plan.sample_every,
        codelets: codelets.clone(),
        ..Protocol::default()
    };
    let started = Instant::now();
    let mut measure = Measure::new(agent.sms.priority.clone(), codelets);
    let report = match graph {
        None => run_in_process(agent, world, &protocol, &mut measure)?,
        Some(graph) => run_graph_in_process(
            graph,
            agent,
            world,
            &protocol,
            &mut measure,
            RunControl::default(),
        )?,
    };
    Ok(RunOutcome {
        report,
        fsm: measure.trials,
        codelets: measure.codelet_trials,
        boxes: world.boxes.iter().map(|b| b.name.clone()).collect(),
        elapsed_s: started.elapsed().as_secs_f64(),
    })
}

/// Per FSM, what the trial in progress has seen.
#[derive(Clone, Default)]
struct Tally {
    beta_sum: f64,
    updates: u64,
    commands: u64,
    n: Option<f64>,
    s: Option<f64>,
}

/// The observer that keeps the per-trial FSM and codelet statistics.
struct Measure {
    names: Vec<String>,
    tallies: Vec<Tally>,
    trials: Vec<BTreeMap<String, FsmTrial>>,
    /// The trial in progress's cued updates per competing codelet (none: not counted).
    cued: BTreeMap<String, u64>,
    codelet_trials: Vec<BTreeMap<String, u64>>,
}

impl Measure {
    fn new(names: Vec<String>, codelets: Vec<String>) -> Self {
        let tallies = vec![Tally::default(); names.len()];
        Self {
            names,
            tallies,
            trials: Vec::new(),
            cued: codelets.into_iter().map(|c| (c, 0)).collect(),
            codelet_trials: Vec::new(),
        }
    }
}

impl Observer for Measure {
    fn on_command(&mut self, command: &MotorCommand) {
        if let Some(t) = self.tallies.get_mut(command.fsm) {
            t.commands += 1;
        }
    }

    fn on_reward(&mut self, _: &Stamp, event: &RewardEvent) {
        let Some(update) = &event.update else { return };
        if let Some(n) = event.codelet.as_ref().and_then(|c| self.cued.get_mut(c)) {
            *n += 1;
        }
        let Some(k) = self.names.iter().position(|n| *n == update.fsm) else {
            return;
        };
        let t = &mut self.tallies[k];
        t.beta_sum += update.beta;
        t.updates += 1;
        t.n = Some(update.n);
        t.s = Some(update.s);
    }

    fn on_trial_end(&mut self, _trial: &TrialReport) {
        let commands: u64 = self.tallies.iter().map(|t| t.commands).sum();
        let trial = self
            .names
            .iter()
            .zip(&mut self.tallies)
            .map(|(name, t)| {
                let fsm = FsmTrial {
                    mean_beta: (t.updates > 0).then(|| t.beta_sum / t.updates as f64),
                    n: t.n,
                    s: t.s,
                    occupancy: if commands == 0 {
                        0.0
                    } else {
                        t.commands as f64 / commands as f64
                    },
                };
                // The error memory goes on across trials; the rest is per trial.
                *t = Tally {
                    n: t.n,
                    s: t.s,
                    ..Tally::default()
                };
                (name.clone(), fsm)
            })
            .collect();
        self.trials.push(trial);
        if !self.cued.is_empty() {
            self.codelet_trials.push(self.cued.clone());
            self.cued.values_mut().for_each(|n| *n = 0);
        }
    }
}
