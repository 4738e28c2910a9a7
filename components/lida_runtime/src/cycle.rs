//! One cognitive cycle, in process: sensory frame in, motor command (and the reward the last
//! command earned) out. Modules run in the order of the data flow; each sees exactly the
//! messages the distributed runtime would deliver to it.

use lida_config::AgentModules;
use lida_core::{
    Broadcast, Component, MotorCommand, RewardEvent, SensorFrame, Situation, SmsCycle, Stamped,
};
use lida_sms::SmsInput;
use serde::Serialize;

/// Sees every message of a cycle, as the distributed runtime would put it on the bus
/// (`component`, `port`, message). `()` sees nothing and costs nothing.
pub trait Tap {
    /// One message.
    fn message<T: Serialize>(&mut self, component: &'static str, port: &'static str, message: &T);
}

impl Tap for () {
    #[inline(always)]
    fn message<T: Serialize>(&mut self, _: &'static str, _: &'static str, _: &T) {}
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

    /// Runs one cycle on `frame`.
    pub fn step(&mut self, frame: &SensorFrame) -> CycleOutput {
        self.step_with(frame, &mut ())
    }

    /// Runs one cycle on `frame`, showing every message to `tap`.
    pub fn step_with(&mut self, frame: &SensorFrame, tap: &mut impl Tap) -> CycleOutput {
        let m = &mut self.modules;
        tap.message("environment", "frame", frame);
        let data = m.sensory_memory.process(frame);
        tap.message("sensory_memory", "data", &data);
        let percept = m.pam.process(&data);
        tap.message("pam", "percept", &percept);
        let situation = m.csm.process(&percept);
        tap.message(
            "csm",
            "situation",
            &Stamped {
                stamp: data.stamp.clone(),
                body: &situation,
            },
        );
        self.coalitions.clear();
        self.coalitions
            .push(m.attention.process((&data.stamp, &situation)));
        tap.message("attention", "coalition", &self.coalitions[0]);
        let broadcast: Option<Broadcast> = m.workspace.process(&self.coalitions);
        tap.message(
            "global_workspace",
            "broadcast",
            &Stamped {
                stamp: data.stamp.clone(),
                body: &broadcast,
            },
        );
        let candidates = broadcast
            .as_ref()
            .map(|b| m.procedural_memory.process(b))
            .unwrap_or_default();
        tap.message(
            "procedural_memory",
            "behaviours",
            &Stamped {
                stamp: data.stamp.clone(),
                body: &candidates,
            },
        );
        let behaviour = broadcast
            .as_ref()
            .and_then(|_| m.action_selection.process(&candidates));
        tap.message(
            "action_selection",
            "behaviour",
            &Stamped {
                stamp: data.stamp.clone(),
                body: &behaviour,
            },
        );
        let out = m.sms.process(SmsInput {
            dorsal: &data,
            broadcast: broadcast.as_ref(),
            behaviour: behaviour.as_ref(),
        });
        let cycle = SmsCycle {
            stamp: data.stamp.clone(),
            broadcast: broadcast.is_some(),
            command: out.command,
            reward: out.reward,
        };
        tap.message("sms", "output", &cycle);
        CycleOutput {
            command: cycle.command,
            reward: cycle.reward,
            broadcast: cycle.broadcast,
            situation,
        }
    }
}
