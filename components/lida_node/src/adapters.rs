//! The adapter: one module of the registry on the bus. It takes the decoded messages of one
//! cycle (one per input of the instance, same stamp), tells the module when a trial starts,
//! runs it through the same [`Module`] interface as the in-process executor, and encodes its
//! outputs. There is no second implementation of any module here, and nothing per kind.

use crate::message::{Body, Message};
use lida_graph::Instance;
use lida_runtime::checkpoint::{CheckpointError, ComponentCheckpoint, RunCheckpoint};
use lida_runtime::{Inputs, Module, ModuleError};

/// A cycle's inputs did not fit together.
#[derive(Debug, thiserror::Error)]
pub enum CycleError {
    /// Inputs of different cycles were paired: a message was lost or duplicated.
    #[error(
        "{component}: input {port} is stamped trial {got_trial} step {got_step}, expected trial {trial} step {step}"
    )]
    OutOfStep {
        /// The component.
        component: String,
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
    /// No input at all (cannot happen: a built-in module has inputs).
    #[error("{component}: a cycle without inputs")]
    NoInputs {
        /// The component.
        component: String,
    },
    /// The module failed (the SMS's learning-rate policy gave a β not finite in [0, 1]).
    #[error("{component}: {source}")]
    Module {
        /// The component.
        component: String,
        /// The module's words.
        source: ModuleError,
    },
    /// The SMS's learning-rate policy gave a β that is not finite in [0, 1].
    #[error("sms: {0}")]
    Policy(#[from] lida_sms::PolicyError),
    /// The module's checkpoint could not be taken.
    #[error("{0}")]
    Checkpoint(#[from] CheckpointError),
    /// A body did not encode (cannot happen for the cycle's types).
    #[error("{component}: encoding its output: {source}")]
    Encode {
        /// The component.
        component: String,
        /// serde's words.
        source: serde_json::Error,
    },
}

/// One module on the bus.
pub struct Adapter {
    name: String,
    module: Box<dyn Module>,
    stateful: bool,
    /// Per input port of its kind: the indices of the instance's inputs that feed it.
    ports: Vec<Vec<usize>>,
    trial: Option<u32>,
    /// Free-run: inputs of different cycles may be combined (no stamp check).
    pub asynchronous: bool,
    /// Take a checkpoint of the module at the start of every trial.
    pub checkpoints: bool,
    /// The checkpoint taken at the start of the trial of the last cycle, to publish.
    checkpoint: Option<ComponentCheckpoint>,
    /// The cycle's input bodies and their own stamps (kept to reuse their allocations).
    slots: Vec<Option<Body>>,
    stamps: Vec<lida_core::Stamp>,
    out: Vec<Body>,
}

impl Adapter {
    /// The adapter of `instance` over its freshly built `module`.
    pub fn new(instance: &Instance, module: Box<dyn Module>, stateful: bool) -> Self {
        let ports = instance.kind().map_or_else(Vec::new, |kind| {
            kind.inputs()
                .map(|spec| {
                    (0..instance.inputs.len())
                        .filter(|&i| instance.inputs[i].port == spec.name)
                        .collect()
                })
                .collect()
        });
        Self {
            name: instance.name.clone(),
            module,
            stateful,
            ports,
            trial: None,
            asynchronous: false,
            checkpoints: false,
            checkpoint: None,
            slots: Vec::new(),
            stamps: Vec::new(),
            out: Vec::with_capacity(1),
        }
    }

    /// Puts the module's state from `checkpoint` back (a restarted or resumed run).
    pub fn restore(&mut self, checkpoint: &RunCheckpoint) -> Result<(), CheckpointError> {
        match checkpoint.modules.get(&self.name) {
            Some(state) => self.module.restore(state),
            None => Ok(()),
        }
    }

    /// The checkpoint taken at the start of a trial by the last cycle, if it took one.
    pub fn take_checkpoint(&mut self) -> Option<ComponentCheckpoint> {
        self.checkpoint.take()
    }

    /// The module (for a live parameter change to take its place).
    pub fn module_mut(&mut self) -> &mut Box<dyn Module> {
        &mut self.module
    }

    /// The SMS, if this module is one.
    pub fn sms(&mut self) -> Option<&mut lida_sms::SensoryMotorSystem> {
        self.module.sms()
    }

    /// The module's checkpoint at the start of trial `trial`, if it keeps state.
    fn checkpoint_at(&self, trial: u32) -> Result<Option<ComponentCheckpoint>, CheckpointError> {
        if !self.stateful {
            return Ok(None);
        }
        let json = |source| CheckpointError::Json {
            component: self.name.clone(),
            source,
        };
        let Some(snapshot) = self.module.snapshot().map_err(json)? else {
            return Ok(None);
        };
        let state = snapshot.state().map_err(json)?;
        Ok(Some(ComponentCheckpoint { trial, state }))
    }

    /// The stamp of the cycle `inputs` belong to: the first input's, which every other input
    /// must share in lockstep (free-run combines inputs of different cycles).
    fn cycle_stamp(&self, inputs: &[Message]) -> Result<lida_core::Stamp, CycleError> {
        let component = || self.name.clone();
        let first = &inputs
            .first()
            .ok_or_else(|| CycleError::NoInputs {
                component: component(),
            })?
            .stamp;
        for (port, input) in inputs.iter().enumerate() {
            let s = &input.stamp;
            if !self.asynchronous && (s.trial, s.step) != (first.trial, first.step) {
                return Err(CycleError::OutOfStep {
                    component: component(),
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
    pub fn cycle(&mut self, inputs: Vec<Message>) -> Result<Vec<Vec<u8>>, CycleError> {
        let stamp = self.cycle_stamp(&inputs)?;
        if self.trial != Some(stamp.trial) {
            self.trial = Some(stamp.trial);
            self.module.start_trial(stamp.trial);
            if self.checkpoints {
                self.checkpoint = self.checkpoint_at(stamp.trial)?;
            }
        }
        self.slots.clear();
        self.stamps.clear();
        for message in inputs {
            self.stamps.push(message.stamp);
            self.slots.push(Some(message.body));
        }
        self.out.clear();
        let inputs = Inputs::with_stamps(&self.slots, &self.ports, &self.stamps);
        let processed = self.module.process(&stamp, &inputs, &mut self.out);
        match processed {
            Ok(()) => {}
            Err(ModuleError::Policy(e)) => return Err(e.into()),
            Err(source) => {
                return Err(CycleError::Module {
                    component: self.name.clone(),
                    source,
                });
            }
        }
        let mut payloads = Vec::with_capacity(self.out.len());
        for body in self.out.drain(..) {
            let mut payload = Vec::with_capacity(256);
            body.encode(&stamp, &mut payload)
                .map_err(|source| CycleError::Encode {
                    component: self.name.clone(),
                    source,
                })?;
            payloads.push(payload);
        }
        Ok(payloads)
    }
}
