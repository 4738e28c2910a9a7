//! One cognitive cycle, in process: sensory frame in, motor command (and the reward the last
//! command earned) out. Modules run in the order of the data flow; each sees exactly the
//! messages the distributed runtime would deliver to it.

use lida_config::AgentModules;
use lida_core::{Broadcast, Component, MotorCommand, RewardEvent, SensorFrame, Situation};
use lida_sms::SmsInput;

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

    /// Runs one cycle on `frame`.
    pub fn step(&mut self, frame: &SensorFrame) -> CycleOutput {
        let m = &mut self.modules;
        let data = m.sensory_memory.process(frame);
        let percept = m.pam.process(&data);
        let situation = m.csm.process(&percept);
        self.coalitions.clear();
        self.coalitions
            .push(m.attention.process((&data.stamp, &situation)));
        let broadcast: Option<Broadcast> = m.workspace.process(&self.coalitions);
        let behaviour = broadcast.as_ref().and_then(|b| {
            let candidates = m.procedural_memory.process(b);
            m.action_selection.process(&candidates)
        });
        let out = m.sms.process(SmsInput {
            dorsal: &data,
            broadcast: broadcast.as_ref(),
            behaviour: behaviour.as_ref(),
        });
        CycleOutput {
            command: out.command,
            reward: out.reward,
            broadcast: broadcast.is_some(),
            situation,
        }
    }
}
