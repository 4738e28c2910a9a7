//! Restarts without changing the result (`lida launch --restart`): the launcher gathers the
//! checkpoints every stateful component (and the environment) publishes at the start of each
//! trial, keeps the newest complete one (in the state directory, atomically, if there is
//! one), and when a component dies it stops every node, starts them again and has the run go
//! on from that checkpoint: the start of the trial the death interrupted (or the one before,
//! if that trial's checkpoint was not complete yet). The world is rebuilt at every trial and
//! every random stream derives from (seed, component, trial), so the rerun trial is the same.
//!
//! A checkpoint of trial t is complete when every stateful component's state of t is in and
//! the launcher has seen the first SMS output of trial t (so the trace's length before that
//! trial is known: the rewind cuts the trace back to it).

use super::LaunchError;
use lida_graph::Graph;
use lida_runtime::checkpoint::{ComponentCheckpoint, DriverState, ModuleState, RunCheckpoint};
use lida_runtime::registry;
use lida_runtime::{CheckpointWriter, Protocol, StateDir};
use lida_sms::{AppliedSwitch, SwitchSource};
use std::collections::BTreeMap;

/// How a launch restarts its components.
#[derive(Clone, Debug)]
pub struct RestartOptions {
    /// Restart a component that dies (else the run stops, as without checkpoints).
    pub restart: bool,
    /// The most restarts per component; one more death stops the run naming it.
    pub max_restarts: u32,
    /// Keep the newest complete checkpoint (and the caller's manifest) here.
    pub state_dir: Option<std::path::PathBuf>,
    /// Go on from this checkpoint (`lida launch --resume`).
    pub resume: Option<RunCheckpoint>,
}

impl Default for RestartOptions {
    fn default() -> Self {
        Self {
            restart: false,
            max_restarts: 3,
            state_dir: None,
            resume: None,
        }
    }
}

impl RestartOptions {
    /// Whether the nodes must publish checkpoints.
    pub fn checkpoints(&self) -> bool {
        self.restart || self.state_dir.is_some()
    }
}

/// The parts of the checkpoints of one trial gathered so far.
#[derive(Default)]
struct Parts {
    /// Stateful modules' states, by instance name.
    modules: BTreeMap<String, ModuleState>,
    /// The environment's accounting.
    driver: Option<DriverState>,
    /// The trace's length before the trial's first SMS output (`Some(None)`: no trace).
    trace_len: Option<Option<u64>>,
}

/// The launcher's checkpoints of a run.
pub(super) struct Keeper {
    protocol: Protocol,
    /// Stateful instances: name → the name their state is kept under (the same).
    stateful: BTreeMap<String, String>,
    environment: String,
    /// The component whose state holds the live switches to replay (the SMS).
    learner: String,
    parts: BTreeMap<u32, Parts>,
    latest: Option<RunCheckpoint>,
    /// The state directory's writer thread, fed the newest checkpoints (joined on drop, so
    /// the last one is written).
    writer: Option<CheckpointWriter>,
    /// Restarts so far, per component.
    restarts: BTreeMap<String, u32>,
    max_restarts: u32,
    /// The live learning-rate switches the SMS applied (`lida policy set`): a rewind has
    /// those of the part rerun apply again where they took effect.
    live_switches: Vec<AppliedSwitch>,
}

impl Keeper {
    /// The keeper of `graph`'s run under `protocol`, starting from `resume` if given.
    pub(super) fn new(
        graph: &Graph,
        protocol: &Protocol,
        options: &RestartOptions,
    ) -> Result<Self, LaunchError> {
        // A state is kept under its instance's name, as the in-process executor keeps it.
        let stateful = graph
            .instances
            .iter()
            .filter(|i| i.kind().is_some_and(|k| registry::kind(k).stateful))
            .map(|i| (i.name.clone(), i.name.clone()))
            .collect();
        let state_dir = options
            .state_dir
            .as_deref()
            .map(StateDir::create)
            .transpose()
            .map_err(|e| LaunchError::Checkpoint(e.to_string()))?;
        Ok(Self {
            protocol: protocol.clone(),
            stateful,
            environment: graph.environment_name().to_owned(),
            learner: graph.learner_name().to_owned(),
            parts: BTreeMap::new(),
            latest: options.resume.clone(),
            writer: state_dir.map(CheckpointWriter::spawn),
            restarts: BTreeMap::new(),
            max_restarts: options.max_restarts,
            live_switches: Vec::new(),
        })
    }

    /// A component's checkpoint message (on `<component>/checkpoint`).
    pub(super) fn on_checkpoint(&mut self, component: &str, bytes: &[u8]) {
        let key = format!("{component}/{}", lida_graph::ports::CHECKPOINT_PORT);
        let checkpoint: ComponentCheckpoint = match lida_transport::decode(&key, bytes) {
            Ok(c) => c,
            Err(e) => return tracing::error!("dropped a message: {e}"),
        };
        let parts = self.parts.entry(checkpoint.trial).or_default();
        if component == self.environment {
            match checkpoint.state.parse() {
                Ok(driver) => parts.driver = Some(driver),
                Err(e) => return tracing::error!("dropped the environment's checkpoint: {e}"),
            }
        } else if let Some(kind) = self.stateful.get(component) {
            parts.modules.insert(kind.clone(), checkpoint.state);
        }
        self.complete(checkpoint.trial);
    }

    /// The SMS applied a learning-rate switch (on `sms/learning_rate/applied`): a live one is
    /// kept, once, for a rewind to replay.
    pub(super) fn on_applied(&mut self, key: &str, bytes: &[u8]) {
        match lida_transport::decode::<AppliedSwitch>(key, bytes) {
            Ok(a) if a.source == SwitchSource::Live && !self.live_switches.contains(&a) => {
                self.live_switches.push(a);
            }
            Ok(_) => {}
            Err(e) => tracing::error!("dropped a message: {e}"),
        }
    }

    /// The first SMS output of `trial` arrived; the trace was `trace_len` long before it.
    pub(super) fn on_trial_output(&mut self, trial: u32, trace_len: Option<u64>) {
        self.parts.entry(trial).or_default().trace_len = Some(trace_len);
        self.complete(trial);
    }

    /// Makes the checkpoint of `trial` the newest if every part of it is in.
    fn complete(&mut self, trial: u32) {
        let Some(parts) = self.parts.get(&trial) else {
            return;
        };
        let (Some(driver), Some(trace_len)) = (&parts.driver, parts.trace_len) else {
            return;
        };
        if self
            .stateful
            .values()
            .any(|k| !parts.modules.contains_key(k))
        {
            return;
        }
        let checkpoint = RunCheckpoint {
            protocol: Protocol {
                resume: None,
                checkpoints: false,
                wait_for: Vec::new(),
                ..self.protocol.clone()
            },
            driver: driver.clone(),
            modules: parts.modules.clone(),
            trace_len,
        };
        if let Some(writer) = &self.writer {
            // Written on a thread of its own: a slow disk must not keep the launcher from
            // draining the SMS's outputs (whose full buffers would stall the run).
            writer.send(checkpoint.clone());
        }
        self.latest = Some(checkpoint);
        self.parts = self.parts.split_off(&(trial + 1));
    }

    /// `component` died: the checkpoint to go on from (`None`: the run's start), or the error
    /// that stops the run once it died more than `max_restarts` times.
    pub(super) fn rewind(&mut self, component: &str) -> Result<Option<RunCheckpoint>, LaunchError> {
        let restarts = self.restarts.entry(component.to_owned()).or_default();
        if *restarts >= self.max_restarts {
            return Err(LaunchError::TooManyRestarts {
                component: component.to_owned(),
                restarts: *restarts,
            });
        }
        *restarts += 1;
        self.parts.clear();
        let Some(mut checkpoint) = self.latest.clone() else {
            return Ok(None);
        };
        self.replay_live_switches(&mut checkpoint)?;
        Ok(Some(checkpoint))
    }

    /// Has the live switches applied from `checkpoint`'s trial on apply again in the rerun, at
    /// their stamps: they go into the SMS state's switches to replay.
    fn replay_live_switches(&self, checkpoint: &mut RunCheckpoint) -> Result<(), LaunchError> {
        let trial = checkpoint.trial();
        let rerun: Vec<&AppliedSwitch> = self
            .live_switches
            .iter()
            .filter(|a| a.trial >= trial)
            .collect();
        let sms = self.learner.as_str();
        let (false, Some(state)) = (rerun.is_empty(), checkpoint.modules.get_mut(sms)) else {
            return Ok(());
        };
        let bad = |e: serde_json::Error| LaunchError::Checkpoint(format!("the SMS's state: {e}"));
        let mut sms_state: lida_sms::SmsState = state.parse().map_err(bad)?;
        for applied in rerun {
            sms_state.switches.replay_live(applied);
        }
        *state = ModuleState::of(&sms_state).map_err(bad)?;
        Ok(())
    }
}
