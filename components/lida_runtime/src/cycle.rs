//! One cognitive cycle, in process: sensory frame in, motor command (and the reward the last
//! command earned) out. Modules run in the order of the data flow; each sees exactly the
//! messages the distributed runtime would deliver to it.

use lida_config::AgentModules;
use lida_core::{
    Behaviour, Broadcast, Coalition, Component, MotorCommand, Percept, RewardEvent, SensorFrame,
    SensoryData, Situation, SmsCycle, Stamp, Stamped,
};
use lida_graph::{PortSpec, ports};
use lida_sms::{PolicyError, SmsInput};

/// Every message of one cycle, owned, as the distributed runtime would put them on the bus.
/// The cycle moves its intermediate results in here instead of dropping them, so building it
/// costs a clone of the frame and of the situation; encoding happens wherever the holder wants
/// (a recorder does it on its own thread).
#[derive(Clone, Debug, PartialEq)]
pub struct CycleMessages {
    /// `environment/frame`.
    pub frame: SensorFrame,
    /// `sensory_memory/data`.
    pub data: SensoryData,
    /// `pam/percept`.
    pub percept: Percept,
    /// `csm/situation` (stamped with the cycle's stamp).
    pub situation: Situation,
    /// `attention/coalition`.
    pub coalition: Coalition,
    /// `global_workspace/broadcast`.
    pub broadcast: Option<Broadcast>,
    /// `procedural_memory/behaviours`.
    pub behaviours: Vec<Behaviour>,
    /// `action_selection/behaviour`.
    pub behaviour: Option<Behaviour>,
    /// `sms/output`.
    pub sms: SmsCycle,
}

impl CycleMessages {
    /// The virtual time of the cycle.
    pub fn virtual_ns(&self) -> u64 {
        self.frame.stamp.virtual_ns
    }

    /// Encodes each message as the JSON its node publishes and hands it to `sink` with its
    /// port (the port table's row), in the order of the data flow.
    pub fn encode(
        &self,
        sink: &mut impl FnMut(&'static PortSpec, &[u8]),
    ) -> Result<(), serde_json::Error> {
        let stamp = &self.data.stamp;
        let mut buffer = Vec::with_capacity(1024);
        let mut put = |port: &'static PortSpec, message: &dyn erased::Json| {
            buffer.clear();
            message.write_json(&mut buffer)?;
            sink(port, &buffer);
            Ok::<(), serde_json::Error>(())
        };
        put(&ports::ENVIRONMENT_FRAME, &self.frame)?;
        put(&ports::SENSORY_MEMORY_DATA, &self.data)?;
        put(&ports::PAM_PERCEPT, &self.percept)?;
        put(&ports::CSM_SITUATION, &stamped(stamp, &self.situation))?;
        put(&ports::ATTENTION_COALITION, &self.coalition)?;
        let broadcast = stamped(stamp, &self.broadcast);
        put(&ports::GLOBAL_WORKSPACE_BROADCAST, &broadcast)?;
        let behaviours = stamped(stamp, &self.behaviours);
        put(&ports::PROCEDURAL_MEMORY_BEHAVIOURS, &behaviours)?;
        let behaviour = stamped(stamp, &self.behaviour);
        put(&ports::ACTION_SELECTION_BEHAVIOUR, &behaviour)?;
        put(&ports::SMS_OUTPUT, &self.sms)
    }
}

fn stamped<'a, T>(stamp: &Stamp, body: &'a T) -> Stamped<&'a T> {
    Stamped {
        stamp: stamp.clone(),
        body,
    }
}

/// Writing any serialisable message through one non-generic closure.
mod erased {
    /// A message that writes itself as JSON.
    pub trait Json {
        fn write_json(&self, out: &mut Vec<u8>) -> Result<(), serde_json::Error>;
    }

    impl<T: serde::Serialize> Json for T {
        fn write_json(&self, out: &mut Vec<u8>) -> Result<(), serde_json::Error> {
            serde_json::to_writer(out, self)
        }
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
    /// The situation the CSM built.
    pub situation: Situation,
}

/// The agent's modules, wired for in-process execution.
#[derive(Debug)]
pub struct CognitiveCycle {
    /// The modules (public for inspection by tools and tests).
    pub modules: AgentModules,
    coalitions: Vec<lida_core::Coalition>,
}

impl CognitiveCycle {
    /// Wires these modules.
    pub fn new(modules: AgentModules) -> Self {
        Self {
            modules,
            coalitions: Vec::with_capacity(1),
        }
    }

    /// Tells every module a trial starts.
    pub fn start_trial(&mut self, trial: u32) {
        let m = &mut self.modules;
        m.sensory_memory.start_trial(trial);
        m.pam.start_trial(trial);
        m.csm.start_trial(trial);
        m.attention.start_trial(trial);
        m.workspace.start_trial(trial);
        m.procedural_memory.start_trial(trial);
        m.action_selection.start_trial(trial);
        m.sms.start_trial(trial);
    }

    /// Runs one cycle on `frame`. Fails only when the learning-rate policy gives an invalid β.
    pub fn step(&mut self, frame: &SensorFrame) -> Result<CycleOutput, PolicyError> {
        Ok(self.run(frame)?.0)
    }

    /// Runs one cycle on `frame` and keeps every message it passed between modules (the frame
    /// among them: it is moved in, not copied).
    pub fn step_with_messages(
        &mut self,
        frame: SensorFrame,
    ) -> Result<(CycleOutput, CycleMessages), PolicyError> {
        let (out, parts) = self.run(&frame)?;
        let messages = CycleMessages {
            frame,
            data: parts.data,
            percept: parts.percept,
            situation: out.situation.clone(),
            coalition: self.coalitions[0].clone(),
            broadcast: parts.broadcast,
            behaviours: parts.behaviours,
            behaviour: parts.behaviour,
            sms: parts.sms,
        };
        Ok((out, messages))
    }

    fn run(&mut self, frame: &SensorFrame) -> Result<(CycleOutput, Parts), PolicyError> {
        let m = &mut self.modules;
        let data = m.sensory_memory.process(frame);
        let percept = m.pam.process(&data);
        let situation = m.csm.process(&percept);
        self.coalitions.clear();
        self.coalitions
            .push(m.attention.process((&data.stamp, &situation)));
        let broadcast: Option<Broadcast> = m.workspace.process(&self.coalitions);
        let behaviours = broadcast
            .as_ref()
            .map(|b| m.procedural_memory.process(b))
            .unwrap_or_default();
        let behaviour = broadcast
            .as_ref()
            .and_then(|_| m.action_selection.process(&behaviours));
        let out = m.sms.process(SmsInput {
            dorsal: &data,
            broadcast: broadcast.as_ref(),
            behaviour: behaviour.as_ref(),
        })?;
        let sms = SmsCycle {
            stamp: data.stamp.clone(),
            broadcast: broadcast.is_some(),
            command: out.command,
            reward: out.reward,
        };
        let output = CycleOutput {
            command: sms.command.clone(),
            reward: sms.reward.clone(),
            broadcast: sms.broadcast,
            situation,
        };
        let parts = Parts {
            data,
            percept,
            broadcast,
            behaviours,
            behaviour,
            sms,
        };
        Ok((output, parts))
    }
}

/// The intermediate results of a cycle that [`CycleMessages`] carries.
struct Parts {
    data: SensoryData,
    percept: Percept,
    broadcast: Option<Broadcast>,
    behaviours: Vec<Behaviour>,
    behaviour: Option<Behaviour>,
    sms: SmsCycle,
}
