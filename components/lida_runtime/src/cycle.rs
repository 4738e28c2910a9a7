//! One cognitive cycle, in process: the graph's [`Schedule`] executed over the modules the
//! registry built for its instances. A sensory frame goes into the environment's slot, every
//! module runs in the schedule's order on its input slots and fills its output slots, and the
//! slot wired to the environment's motor input gives the command (and the reward the last
//! command earned). Each module sees exactly the messages a node would deliver to it.

use crate::checkpoint::{CheckpointError, ModuleState};
use crate::module::{Body, Inputs, Module, ModuleError, SharedSnapshot};
use crate::registry::{self, BuildContext, BuildError};
use crate::schedule::{Schedule, ScheduleError};
use lida_core::{MotorCommand, RewardEvent, SensorFrame, SmsCycle, Stamp, Stamped};
use lida_graph::{Graph, PortRef};
use std::collections::BTreeMap;
use std::sync::Arc;

/// Every message of one cycle, owned, as the distributed runtime would put them on the bus:
/// each slot's body under the cycle's one stamp. The executor moves its slots in here instead
/// of dropping them; encoding happens wherever the holder wants (a recorder does it on its
/// own thread).
#[derive(Clone, Debug, PartialEq)]
pub struct CycleMessages {
    /// The cycle.
    pub stamp: Stamp,
    /// The output of each slot (the schedule's).
    pub ports: Arc<Vec<PortRef>>,
    /// The body of each slot.
    pub bodies: Vec<Option<Body>>,
    frame: usize,
    motor: usize,
}

impl CycleMessages {
    /// The cycle's stamp.
    pub fn stamp(&self) -> &Stamp {
        &self.stamp
    }

    /// The virtual time of the cycle.
    pub fn virtual_ns(&self) -> u64 {
        self.stamp.virtual_ns
    }

    /// The environment's sensory frame.
    pub fn frame(&self) -> Option<&SensorFrame> {
        match self.bodies.get(self.frame)? {
            Some(Body::Frame(f)) => Some(f),
            _ => None,
        }
    }

    /// What the environment's motor input received (the SMS's output).
    pub fn motor(&self) -> Option<&SmsCycle> {
        match self.bodies.get(self.motor)? {
            Some(Body::Sms(s)) => Some(s),
            _ => None,
        }
    }

    /// Encodes each message as the JSON its node publishes (`{"stamp", "body"}`) and hands
    /// it to `sink` with its slot and output, in the graph's order.
    pub fn encode(
        &self,
        sink: &mut impl FnMut(usize, &PortRef, &[u8]),
    ) -> Result<(), serde_json::Error> {
        let mut buffer = Vec::with_capacity(1024);
        for (slot, (port, body)) in self.ports.iter().zip(&self.bodies).enumerate() {
            let Some(body) = body else { continue };
            buffer.clear();
            body.encode(&self.stamp, &mut buffer)?;
            sink(slot, port, &buffer);
        }
        Ok(())
    }
}

/// What one cycle produced.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CycleOutput {
    /// The command for the environment (none on a closing cycle or without a behaviour).
    pub command: Option<MotorCommand>,
    /// The reward the previous command earned (cued by this cycle's broadcast).
    pub reward: Option<RewardEvent>,
    /// Whether the Global Workspace broadcast in this cycle.
    pub broadcast: bool,
    /// The attention codelet whose coalition won the broadcast.
    pub codelet: Option<String>,
}

/// Why a graph could not be made into an in-process executor.
#[derive(Debug, thiserror::Error)]
pub enum ExecutorError {
    /// The graph has no in-process schedule.
    #[error(transparent)]
    Schedule(#[from] ScheduleError),
    /// A module could not be built.
    #[error(transparent)]
    Build(#[from] BuildError),
}

/// One instance's module in the executor.
#[derive(Debug)]
struct Turn {
    name: String,
    module: Box<dyn Module>,
    stateful: bool,
    meter: lida_metrics::Meter, // metrics
}

/// The graph's modules, run in process in the schedule's order.
#[derive(Debug)]
pub struct Executor {
    schedule: Schedule,
    turns: Vec<Turn>,
    slots: Vec<Option<Body>>,
    out: Vec<Body>,
}

impl Executor {
    /// Builds every instance of `graph` with the registry and schedules them.
    pub fn new(graph: &Graph, ctx: &BuildContext<'_>) -> Result<Self, ExecutorError> {
        let schedule = Schedule::of(graph)?;
        let turns = schedule
            .steps
            .iter()
            .map(|step| {
                let instance = &graph.instances[step.instance];
                Ok(Turn {
                    name: instance.name.clone(),
                    module: registry::build(graph, step.instance, ctx)?,
                    stateful: instance.kind().is_some_and(|k| registry::kind(k).stateful),
                    meter: lida_metrics::Meter::off(), // metrics
                })
            })
            .collect::<Result<_, BuildError>>()?;
        Ok(Self {
            slots: vec![None; schedule.slots()],
            out: Vec::with_capacity(2),
            schedule,
            turns,
        })
    }

    /// Meters every instance's cycles in `registry`, as components of run `run` (metrics).
    pub fn metered(&mut self, registry: &lida_metrics::Registry, run: &str) {
        for turn in &mut self.turns {
            turn.meter = registry.meter(run, &turn.name);
        }
    }

    /// Tells every module a trial starts.
    pub fn start_trial(&mut self, trial: u32) {
        for turn in &mut self.turns {
            turn.module.start_trial(trial);
        }
    }

    /// Runs one cycle on `frame`. Fails only when a module does (the SMS's learning-rate
    /// policy giving an invalid β).
    pub fn step(&mut self, frame: Stamped<SensorFrame>) -> Result<CycleOutput, ModuleError> {
        let stamp = frame.stamp;
        self.run(&stamp, frame.body)?;
        Ok(self.output(false))
    }

    /// Runs one cycle on `frame` and keeps every message it passed between modules.
    pub fn step_with_messages(
        &mut self,
        frame: Stamped<SensorFrame>,
    ) -> Result<(CycleOutput, CycleMessages), ModuleError> {
        let stamp = frame.stamp;
        self.run(&stamp, frame.body)?;
        let output = self.output(true);
        let bodies = std::mem::replace(&mut self.slots, vec![None; self.schedule.slots()]);
        let messages = CycleMessages {
            stamp,
            ports: self.schedule.ports.clone(),
            bodies,
            frame: self.schedule.frame,
            motor: self.schedule.motor,
        };
        Ok((output, messages))
    }

    fn run(&mut self, stamp: &Stamp, frame: SensorFrame) -> Result<(), ModuleError> {
        self.slots[self.schedule.frame] = Some(Body::Frame(frame));
        for (step, turn) in self.schedule.steps.iter().zip(&mut self.turns) {
            self.out.clear();
            let inputs = Inputs::new(&self.slots, &step.inputs);
            let started = turn.meter.start(); // metrics
            turn.module.process(stamp, &inputs, &mut self.out)?;
            turn.meter
                .end(started, lida_metrics::Cycle::of(stamp, self.out.len())); // metrics
            let slots = &mut self.slots[step.outputs..step.outputs + step.output_count];
            for (slot, body) in slots.iter_mut().zip(self.out.drain(..)) {
                *slot = Some(body);
            }
        }
        Ok(())
    }

    /// The motor slot's command and reward: moved out, or copied when the slots are kept.
    fn output(&mut self, keep: bool) -> CycleOutput {
        let slot = &mut self.slots[self.schedule.motor];
        let cycle = if keep {
            match slot {
                Some(Body::Sms(cycle)) => Some((**cycle).clone()),
                _ => None,
            }
        } else {
            match slot.take() {
                Some(Body::Sms(cycle)) => Some(*cycle),
                _ => None,
            }
        };
        cycle.map_or_else(CycleOutput::default, |c| CycleOutput {
            command: c.command,
            reward: c.reward,
            broadcast: c.broadcast,
            codelet: c.codelet,
        })
    }

    /// Puts in place the live parameter changes `retuner` has due before the cycle `stamp`
    /// (see [`crate::params`]); returns those made.
    pub fn retune(
        &mut self,
        retuner: &mut crate::params::Retuner,
        stamp: &Stamp,
    ) -> Result<Vec<crate::params::ParamChange>, CheckpointError> {
        let mut made = Vec::new();
        if retuner.is_idle() {
            return Ok(made);
        }
        for ready in retuner.due(stamp) {
            let name = &ready.change.instance;
            if let Some(turn) = self.turns.iter_mut().find(|t| &t.name == name) {
                made.push(ready.install(&mut turn.module)?);
            }
        }
        Ok(made)
    }

    /// The Sensory Motor System among the modules (the first, if several).
    pub fn sms(&mut self) -> Option<&mut lida_sms::SensoryMotorSystem> {
        self.turns.iter_mut().find_map(|t| t.module.sms())
    }

    /// Every stateful module's lasting state, by instance name (cheap: copies, not JSON).
    pub fn snapshot(&self) -> Result<ModulesSnapshot, CheckpointError> {
        let mut states = Vec::new();
        for turn in self.turns.iter().filter(|t| t.stateful) {
            let snapshot = turn
                .module
                .snapshot()
                .map_err(|source| CheckpointError::Json {
                    component: turn.name.clone(),
                    source,
                })?;
            if let Some(snapshot) = snapshot {
                states.push((turn.name.clone(), snapshot));
            }
        }
        Ok(ModulesSnapshot(states))
    }

    /// Puts the states of a checkpoint back, each into the instance of its name.
    pub fn restore(
        &mut self,
        states: &BTreeMap<String, ModuleState>,
    ) -> Result<(), CheckpointError> {
        for turn in &mut self.turns {
            if let Some(state) = states.get(&turn.name) {
                turn.module.restore(state)?;
            }
        }
        Ok(())
    }
}

/// Every stateful module's lasting state in the module's own types: taken at a trial's start
/// by a copy (~10 µs for the paper's SMS), turned into [`ModuleState`]s later, off the run's
/// thread (~25 times as long).
#[derive(Clone, Debug)]
pub struct ModulesSnapshot(Vec<(String, SharedSnapshot)>);

impl ModulesSnapshot {
    /// Its states, by instance name.
    pub fn states(&self) -> Result<BTreeMap<String, ModuleState>, CheckpointError> {
        self.0
            .iter()
            .map(|(name, snapshot)| {
                let state = snapshot.state().map_err(|source| CheckpointError::Json {
                    component: name.clone(),
                    source,
                })?;
                Ok((name.clone(), state))
            })
            .collect()
    }
}
