//! Thin adapters: each puts one module of `AgentModules` on the bus. An adapter takes the
//! decoded messages of one cycle (one per input port, same stamp), tells the module when a
//! trial starts, calls its `process` exactly as `CognitiveCycle` does, and encodes its outputs.
//! There is no second implementation of any module here.

use crate::message::Message;
use lida_config::AgentModules;
use lida_core::{Component, SmsCycle, Stamp, Stamped};
use lida_graph::ComponentKind;
use lida_runtime::checkpoint::{self, CheckpointError, ComponentCheckpoint, RunCheckpoint};
use lida_sms::SmsInput;
use lida_transport::encode;

/// A cycle's inputs did not fit together.
#[derive(Debug, thiserror::Error)]
pub enum CycleError {
    /// Inputs of different cycles were paired: a message was lost or duplicated.
    #[error(
        "{component}: input {port} is stamped trial {got_trial} step {got_step}, expected trial {trial} step {step}"
    )]
    OutOfStep {
        /// The component.
        component: &'static str,
        /// Index of the input port.
        port: usize,
        /// Expected trial.
        trial: u32,
        /// Expected step.
        step: u32,
        /// Trial received.
        got_trial: u32,
        /// Step received.
        got_step: u32,
    },
    /// A message of the wrong kind on a port (cannot happen with the graph's decoding).
    #[error("{component}: unexpected message kind on input {port}")]
    WrongKind {
        /// The component.
        component: &'static str,
        /// Index of the input port.
        port: usize,
    },
    /// The SMS's learning-rate policy gave a β that is not finite in [0, 1].
    #[error("sms: {0}")]
    Policy(#[from] lida_sms::PolicyError),
    /// The module's checkpoint could not be taken.
    #[error("{0}")]
    Checkpoint(#[from] CheckpointError),
}

/// One module on the bus.
pub struct Adapter {
    kind: ComponentKind,
    modules: AgentModules,
    trial: Option<u32>,
    /// Free-run: inputs of different cycles may be combined (no stamp check).
    pub asynchronous: bool,
    /// Take a checkpoint of the module at the start of every trial.
    pub checkpoints: bool,
    /// The checkpoint taken at the start of the trial of the last cycle, to publish.
    checkpoint: Option<ComponentCheckpoint>,
}

impl Adapter {
    /// The adapter of `kind` over freshly built `modules` (only its own module is used).
    pub fn new(kind: ComponentKind, modules: AgentModules) -> Self {
        Self {
            kind,
            modules,
            trial: None,
            asynchronous: false,
            checkpoints: false,
            checkpoint: None,
        }
    }

    /// Puts the module's state from `checkpoint` back (a restarted or resumed run).
    pub fn restore(&mut self, checkpoint: &RunCheckpoint) -> Result<(), CheckpointError> {
        match checkpoint.modules.get(self.kind.name()) {
            Some(state) => checkpoint::restore_module(&mut self.modules, self.kind, state),
            None => Ok(()),
        }
    }

    /// The checkpoint taken at the start of a trial by the last cycle, if it took one.
    pub fn take_checkpoint(&mut self) -> Option<ComponentCheckpoint> {
        self.checkpoint.take()
    }

    /// Which component it is.
    pub fn kind(&self) -> ComponentKind {
        self.kind
    }

    /// The SMS, if this is its adapter.
    pub fn sms(&mut self) -> Option<&mut lida_sms::SensoryMotorSystem> {
        (self.kind == ComponentKind::Sms).then_some(&mut self.modules.sms)
    }

    fn start_trial_if_new(&mut self, stamp: &Stamp) {
        if self.trial == Some(stamp.trial) {
            return;
        }
        self.trial = Some(stamp.trial);
        let t = stamp.trial;
        let m = &mut self.modules;
        match self.kind {
            ComponentKind::Environment => {}
            ComponentKind::SensoryMemory => m.sensory_memory.start_trial(t),
            ComponentKind::Pam => m.pam.start_trial(t),
            ComponentKind::Csm => m.csm.start_trial(t),
            ComponentKind::Attention => m.attention.start_trial(t),
            ComponentKind::GlobalWorkspace => m.workspace.start_trial(t),
            ComponentKind::ProceduralMemory => m.procedural_memory.start_trial(t),
            ComponentKind::ActionSelection => m.action_selection.start_trial(t),
            ComponentKind::Sms => m.sms.start_trial(t),
        }
    }

    /// The module's checkpoint at the start of trial `trial`, if it keeps state.
    fn checkpoint_at(&self, trial: u32) -> Result<Option<ComponentCheckpoint>, CheckpointError> {
        let state = checkpoint::module_state(&self.modules, self.kind)?;
        Ok(state.map(|state| ComponentCheckpoint { trial, state }))
    }

    /// The stamp of the cycle `inputs` belong to: the first input's, which every other input
    /// must share in lockstep (free-run combines inputs of different cycles).
    fn cycle_stamp(&self, inputs: &[Message]) -> Result<Stamp, CycleError> {
        let component = self.kind.name();
        let first = inputs
            .first()
            .ok_or(CycleError::WrongKind { component, port: 0 })?
            .stamp();
        for (port, input) in inputs.iter().enumerate() {
            let s = input.stamp();
            if !self.asynchronous && (s.trial, s.step) != (first.trial, first.step) {
                return Err(CycleError::OutOfStep {
                    component,
                    port,
                    trial: first.trial,
                    step: first.step,
                    got_trial: s.trial,
                    got_step: s.step,
                });
            }
        }
        Ok(first.clone())
    }

    /// Processes one cycle; returns one payload per output port.
    pub fn cycle(&mut self, inputs: &[Message]) -> Result<Vec<Vec<u8>>, CycleError> {
        let component = self.kind.name();
        let first = self.cycle_stamp(inputs)?;
        let new_trial = self.trial != Some(first.trial);
        self.start_trial_if_new(&first);
        if new_trial && self.checkpoints {
            self.checkpoint = self.checkpoint_at(first.trial)?;
        }
        let wrong = |port| CycleError::WrongKind { component, port };
        let m = &mut self.modules;
        let payload = match (self.kind, inputs) {
            (ComponentKind::SensoryMemory, [Message::Frame(f)]) => {
                encode(&m.sensory_memory.process(f))
            }
            (ComponentKind::Pam, [Message::Data(d)]) => encode(&m.pam.process(d)),
            (ComponentKind::Csm, [Message::Percept(p)]) => encode(&Stamped {
                stamp: p.stamp.clone(),
                body: m.csm.process(p),
            }),
            (ComponentKind::Attention, [Message::Situation(s)]) => {
                encode(&m.attention.process((&s.stamp, &s.body)))
            }
            (ComponentKind::GlobalWorkspace, [Message::Coalition(c)]) => {
                let coalitions = std::slice::from_ref(c);
                encode(&Stamped {
                    stamp: c.stamp.clone(),
                    body: m.workspace.process(coalitions),
                })
            }
            (ComponentKind::ProceduralMemory, [Message::Broadcast(b)]) => {
                let body = b
                    .body
                    .as_ref()
                    .map(|b| m.procedural_memory.process(b))
                    .unwrap_or_default();
                encode(&Stamped {
                    stamp: b.stamp.clone(),
                    body,
                })
            }
            (ComponentKind::ActionSelection, [Message::Behaviours(c)]) => encode(&Stamped {
                stamp: c.stamp.clone(),
                body: m.action_selection.process(&c.body),
            }),
            (
                ComponentKind::Sms,
                [
                    Message::Data(d),
                    Message::Broadcast(b),
                    Message::Behaviour(a),
                ],
            ) => {
                let out = m.sms.process(SmsInput {
                    dorsal: d,
                    broadcast: b.body.as_ref(),
                    behaviour: a.body.as_ref(),
                })?;
                encode(&SmsCycle {
                    stamp: d.stamp.clone(),
                    broadcast: b.body.is_some(),
                    command: out.command,
                    reward: out.reward,
                })
            }
            _ => return Err(wrong(0)),
        };
        Ok(vec![payload])
    }
}
