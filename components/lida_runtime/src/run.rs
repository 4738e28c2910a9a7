//! The run protocol (paper section 4): `trials` consecutive trials of `steps` steps; the world
//! is reset at each trial, the agent's rewards and errors databases are kept. Each trial has
//! `steps + 1` sensory cycles: the last one only senses, so that the command of the last step
//! is rewarded too. [`ProtocolDriver`] says what to do when; [`run_graph_in_process`] does it
//! in process, executing the graph's schedule.

use crate::checkpoint::{CheckpointError, PendingCheckpoint, RunCheckpoint};
use crate::cycle::{CycleMessages, Executor, ExecutorError};
use crate::driver::{Action, DriverError, Outcome, ProtocolDriver};
use crate::module::ModuleError;
use crate::registry::BuildContext;
use lida_core::config::{AgentConfig, WorldConfig};
use lida_core::{
    InvalidConfig, MotorCommand, RewardEvent, RunId, SensorFrame, Stamp, Stamped, SubstepFrame,
};
use lida_environment::{TrialMetrics, World, WorldError};
use lida_graph::Graph;
use lida_sms::PolicyError;
use lida_sms::PolicyRegistry;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::sync::Arc;

/// How a run goes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Protocol {
    /// The run id stamped on every message.
    pub run_id: RunId,
    /// Seed of every random stream.
    pub seed: u64,
    /// Trials.
    pub trials: u32,
    /// Steps (commands) per trial.
    pub steps: u32,
    /// The tracked FSM's average reward is sampled every this many steps.
    pub sample_every: u32,
    /// The FSM whose average reward is tracked (the paper's Figure 5 tracks the pusher).
    pub tracked_fsm: String,
    /// Distributed runs only: free-run at this real-time factor instead of lockstep (the
    /// environment advances on its own clock; a command applies when it arrives). The
    /// in-process executor is always lockstep.
    #[serde(default)]
    pub free_run: Option<f64>,
    /// Distributed runs only: further participants (e.g. `recorder`) whose liveliness token
    /// every node must see before it publishes, so that they miss no message.
    #[serde(default)]
    pub wait_for: Vec<String>,
    /// Distributed runs only: go on from this checkpoint (a restarted or resumed launch);
    /// every node puts its module's state back and the environment its accounting.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub resume: Option<Box<crate::checkpoint::RunCheckpoint>>,
    /// Distributed runs only: every stateful component (and the environment) publishes its
    /// checkpoint at the start of every trial (`lida launch --restart` or `--state-dir`).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub checkpoints: bool,
    /// The attention codelets whose broadcasts the report counts (`codelet_wins`): those
    /// competing in the graph's Global Workspace when more than one does
    /// ([`lida_graph::Graph::competitors`]); none for the paper's one codelet.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub codelets: Vec<String>,
}

impl Protocol {
    /// The stamp of cycle `step` of `trial` at virtual time `virtual_ns`.
    pub fn stamp(&self, trial: u32, step: u32, virtual_ns: u64) -> Stamp {
        Stamp {
            run_id: self.run_id.clone(),
            trial,
            step,
            virtual_ns,
            closing: step == self.steps,
        }
    }
}

impl Default for Protocol {
    /// The paper's protocol: 10 trials of 500 steps, sampled every 50 steps, seed 0.
    fn default() -> Self {
        Self {
            run_id: RunId::default(),
            seed: 0,
            trials: 10,
            steps: 500,
            sample_every: 50,
            tracked_fsm: "pusher".into(),
            free_run: None,
            wait_for: Vec::new(),
            resume: None,
            checkpoints: false,
            codelets: Vec::new(),
        }
    }
}

/// Watches a run as it goes. Every method defaults to doing nothing.
pub trait Observer {
    /// A sensory frame was sensed.
    fn on_frame(&mut self, _frame: &Stamped<SensorFrame>) {}
    /// A motor command was applied.
    fn on_command(&mut self, _command: &MotorCommand) {}
    /// An FSM earned a reward (with its Q update in the learned mode), in the cycle `stamp`
    /// whose broadcast cued it.
    fn on_reward(&mut self, _stamp: &Stamp, _event: &RewardEvent) {}
    /// A trial ended.
    fn on_trial_end(&mut self, _trial: &TrialReport) {}
    /// Whether it wants every message of every cycle ([`Observer::on_messages`]): keeping
    /// them costs a clone of the frame and the situation a cycle, so only recorders say yes.
    fn wants_messages(&self) -> bool {
        false
    }
    /// Every message of a cycle, as the distributed runtime would put them on the bus
    /// ([`CycleMessages::encode`] gives the JSON with its component and port). Shared, so that
    /// an observer can keep it (e.g. hand it to a writer thread) without a copy.
    fn on_messages(&mut self, _messages: &Arc<CycleMessages>) {}
    /// The substep frames of the step just applied (only for observers that want messages:
    /// `environment/substeps`, as the distributed environment publishes them).
    fn on_substeps(&mut self, _frames: &[Stamped<SubstepFrame>]) {}
}

impl Observer for () {}

/// Forwards every call to each observer it holds (`&mut O`, `Option<O>`, `(A, B)`).
macro_rules! forward_observer {
    ($($call:ident($($arg:ident: $ty:ty),*)),*) => {
        impl<O: Observer + ?Sized> Observer for &mut O {
            fn wants_messages(&self) -> bool { (**self).wants_messages() }
            $(fn $call(&mut self, $($arg: $ty),*) { (**self).$call($($arg),*) })*
        }
        impl<O: Observer> Observer for Option<O> {
            fn wants_messages(&self) -> bool { self.as_ref().is_some_and(Observer::wants_messages) }
            $(fn $call(&mut self, $($arg: $ty),*) { if let Some(o) = self { o.$call($($arg),*) } })*
        }
        impl<A: Observer, B: Observer> Observer for (A, B) {
            fn wants_messages(&self) -> bool { self.0.wants_messages() || self.1.wants_messages() }
            $(fn $call(&mut self, $($arg: $ty),*) { self.0.$call($($arg),*); self.1.$call($($arg),*) })*
        }
    };
}

forward_observer!(
    on_frame(frame: &Stamped<SensorFrame>),
    on_command(command: &MotorCommand),
    on_reward(stamp: &Stamp, event: &RewardEvent),
    on_trial_end(trial: &TrialReport),
    on_messages(messages: &Arc<CycleMessages>),
    on_substeps(frames: &[Stamped<SubstepFrame>])
);

/// One trial's outcome.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialReport {
    /// Trial index.
    pub trial: u32,
    /// The world's metrics at the trial's end.
    pub metrics: TrialMetrics,
    /// Sum of the tracked FSM's rewards in this trial.
    pub tracked_reward_sum: f64,
    /// Commands executed in this trial.
    pub steps: u32,
}

/// A whole run's outcome.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunReport {
    /// Per trial.
    pub trials: Vec<TrialReport>,
    /// The tracked FSM's average reward so far (sum of its rewards / steps run), every
    /// `sample_every` steps.
    pub tracked_reward_curve: Vec<f64>,
    /// Sum of the tracked FSM's rewards.
    pub tracked_reward_sum: f64,
    /// Commands executed.
    pub steps_run: u64,
    /// Q updates made.
    pub reward_updates: u64,
    /// Conscious broadcasts.
    pub broadcasts: u64,
    /// Commands never rewarded because no broadcast followed them.
    pub missed_updates: u64,
    /// Conscious broadcasts won by each competing attention codelet, when the protocol counts
    /// them (a graph with several codelets); left out of the JSON otherwise.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub codelet_wins: BTreeMap<String, u64>,
    /// Distributed runs: messages the nodes and the launcher dropped from the bus (undecodable,
    /// for another run, or stamped for a cycle not due: a stranger's). Left out of the JSON
    /// when 0, so a run nobody disturbed has the same report in every placement; a disturbed
    /// one differs from it by this field only.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub dropped_messages: u64,
    /// Live parameter changes (`lida param set`), each from the cycle it took effect at, in
    /// that order; left out of the JSON when there were none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub param_changes: Vec<crate::params::ParamChange>,
}

fn is_zero(n: &u64) -> bool {
    *n == 0
}

impl RunReport {
    /// The tracked FSM's average reward over the run.
    pub fn tracked_avg_reward(&self) -> f64 {
        if self.steps_run == 0 {
            0.0
        } else {
            self.tracked_reward_sum / self.steps_run as f64
        }
    }
}

/// Why a run could not go.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The agent config does not fit the world (normally caught by validation first).
    #[error("invalid agent config: {0}")]
    Agent(#[from] InvalidConfig),
    /// The world could not be built or stepped.
    #[error("world: {0}")]
    World(#[from] WorldError),
    /// The tracked FSM is not in the network.
    #[error("protocol: FSM `{0}` (to track) is not in the agent's network")]
    UnknownTrackedFsm(String),
    /// Sampling interval of zero.
    #[error("protocol: sample_every must be at least 1")]
    ZeroSampling,
    /// The protocol driver was driven out of order (a bug of the executor, not of the input).
    #[error("protocol: {0}")]
    Driver(#[from] DriverError),
    /// The learning-rate policy gave a β that is not finite in [0, 1].
    #[error("{0}")]
    Policy(#[from] PolicyError),
    /// A module failed in a cycle (other than by its policy: [`RunError::Policy`]).
    #[error("{0}")]
    Module(ModuleError),
    /// The graph has no in-process executor (an external component) or a module could not
    /// be built.
    #[error("{0}")]
    Executor(#[from] ExecutorError),
    /// A checkpoint could not be taken, saved or put back.
    #[error("{0}")]
    Checkpoint(#[from] CheckpointError),
}

impl From<ModuleError> for RunError {
    fn from(e: ModuleError) -> Self {
        match e {
            ModuleError::Policy(e) => RunError::Policy(e),
            e => RunError::Module(e),
        }
    }
}

/// Called at the start of every trial with the run's checkpoint there (still to be built:
/// [`PendingCheckpoint::build`]), and the observer (so that it can flush what it wrote and
/// say how much: [`PendingCheckpoint::trace_len`]).
pub type CheckpointHook<'a, O> =
    &'a mut dyn FnMut(PendingCheckpoint, &mut O) -> Result<(), CheckpointError>;

/// Where an in-process run starts, and what it does at each trial's start.
pub struct RunControl<'a, O> {
    /// Go on from this checkpoint (of the same configs and protocol) instead of from the
    /// first trial.
    pub resume: Option<RunCheckpoint>,
    /// Take a checkpoint at the start of every trial and hand it here.
    pub checkpoints: Option<CheckpointHook<'a, O>>,
}

impl<O> Default for RunControl<'_, O> {
    fn default() -> Self {
        Self {
            resume: None,
            checkpoints: None,
        }
    }
}

/// Runs `agent` in `world` under `protocol`, in one process, lockstep, with the paper's graph.
pub fn run_in_process(
    agent: &AgentConfig,
    world: &WorldConfig,
    protocol: &Protocol,
    observer: &mut impl Observer,
) -> Result<RunReport, RunError> {
    run_in_process_controlled(agent, world, protocol, observer, RunControl::default())
}

/// [`run_in_process`], resumed from a checkpoint and/or taking them, as `control` says.
pub fn run_in_process_controlled<O: Observer>(
    agent: &AgentConfig,
    world: &WorldConfig,
    protocol: &Protocol,
    observer: &mut O,
    control: RunControl<'_, O>,
) -> Result<RunReport, RunError> {
    let graph = lida_config::default_graph().config;
    run_graph_in_process(&graph, agent, world, protocol, observer, control)
}

/// Runs the schedule of `graph` in one process, lockstep: its modules built by the registry
/// from `agent` and `world`, the protocol driven as `control` says.
pub fn run_graph_in_process<O: Observer>(
    graph: &Graph,
    agent: &AgentConfig,
    world: &WorldConfig,
    protocol: &Protocol,
    observer: &mut O,
    control: RunControl<'_, O>,
) -> Result<RunReport, RunError> {
    let policies = PolicyRegistry::with_builtins();
    let ctx = BuildContext::new(agent, world, protocol.seed, &policies)?;
    let executor = Executor::new(graph, &ctx)?;
    let mut world = World::seeded(world, protocol.seed)?;
    run_controlled(executor, &mut world, protocol, observer, control)
}

/// Runs an already-built executor in an already-built world (benchmarks reuse them).
pub fn run_with(
    executor: Executor,
    world: &mut World,
    protocol: &Protocol,
    observer: &mut impl Observer,
) -> Result<RunReport, RunError> {
    run_controlled(executor, world, protocol, observer, RunControl::default())
}

/// [`run_with`], resumed from a checkpoint and/or taking them, as `control` says.
pub fn run_controlled<O: Observer>(
    mut cycle: Executor,
    world: &mut World,
    protocol: &Protocol,
    observer: &mut O,
    mut control: RunControl<'_, O>,
) -> Result<RunReport, RunError> {
    if protocol.sample_every == 0 {
        return Err(RunError::ZeroSampling);
    }
    let tracked = cycle
        .sms()
        .and_then(|sms| sms.fsm_index(&protocol.tracked_fsm))
        .ok_or_else(|| RunError::UnknownTrackedFsm(protocol.tracked_fsm.clone()))?;
    let mut driver = match control.resume.take() {
        Some(checkpoint) => {
            cycle.restore(&checkpoint.modules)?;
            ProtocolDriver::resume(
                protocol.clone(),
                world.step_duration_ns(),
                checkpoint.driver,
            )
        }
        None => ProtocolDriver::new(protocol.clone(), world.step_duration_ns(), tracked),
    };
    // Keeping every message costs time: only for observers that want them (recorders).
    let recording = observer.wants_messages();
    // The command of the cycle in flight, for the observer once it is applied.
    let mut chosen: Option<MotorCommand> = None;
    loop {
        match driver.next_action()? {
            Action::ResetWorld { trial } => {
                world.start_trial(trial);
                cycle.start_trial(trial);
                if let Some(hook) = control.checkpoints.as_mut() {
                    let checkpoint = PendingCheckpoint {
                        protocol: protocol.clone(),
                        driver: driver.checkpoint().ok_or(DriverError::OutOfOrder {
                            call: "take a checkpoint",
                            state: "is not at a trial's start",
                        })?,
                        modules: cycle.snapshot()?,
                        trace_len: None,
                    };
                    hook(checkpoint, observer)?;
                }
            }
            Action::Sense(stamp) => {
                let frame = world.sense(stamp);
                observer.on_frame(&frame);
                chosen = think(&mut cycle, frame, &mut driver, recording, observer)?;
            }
            Action::Apply { stamp, command } => {
                apply(world, &stamp, command, recording, observer)?;
                if let Some(command) = chosen.take() {
                    observer.on_command(&command);
                }
            }
            Action::EndTrial { .. } => {
                observer.on_trial_end(driver.end_trial(world.metrics())?);
            }
            Action::Finished => return Ok(driver.finish()),
        }
    }
}

/// Runs the cognitive cycle on `frame` and hands its outcome to the driver; returns the
/// command it chose.
fn think(
    cycle: &mut Executor,
    frame: Stamped<SensorFrame>,
    driver: &mut ProtocolDriver,
    recording: bool,
    observer: &mut impl Observer,
) -> Result<Option<MotorCommand>, RunError> {
    let (out, stamp) = if recording {
        let (out, messages) = cycle.step_with_messages(frame)?;
        let messages = Arc::new(messages);
        observer.on_messages(&messages);
        (out, messages.stamp.clone())
    } else {
        let stamp = frame.stamp.clone();
        (cycle.step(frame)?, stamp)
    };
    if let Some(event) = &out.reward {
        observer.on_reward(&stamp, event);
    }
    driver.outcome(Outcome {
        stamp: &stamp,
        broadcast: out.broadcast,
        reward: out.reward.as_ref(),
        command: out.command.as_ref().map(|c| c.command),
        codelet: out.codelet.as_deref(),
    })?;
    Ok(out.command)
}

/// Steps the world with `command`; the substep frames only for an observer that records them.
fn apply(
    world: &mut World,
    stamp: &Stamp,
    command: Option<usize>,
    recording: bool,
    observer: &mut impl Observer,
) -> Result<(), RunError> {
    let mut substeps = Vec::new();
    world.apply_observed(command, |substep, w| {
        if recording {
            let frame = SubstepFrame {
                substep,
                robot: w.robot_pose(),
                boxes: w.box_poses(),
            };
            substeps.push(Stamped::new(stamp.clone(), frame));
        }
    })?;
    if recording {
        observer.on_substeps(&substeps);
    }
    Ok(())
}
