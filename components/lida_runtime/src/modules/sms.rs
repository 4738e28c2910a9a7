//! The Sensory Motor System in the registry: the dorsal stream, the broadcast and the selected
//! behaviour in, the motor command and the reward the last command earned out. It keeps its
//! rewards and errors databases, policies and switches across trials.

use crate::checkpoint::{CheckpointError, ModuleState};
use crate::expect_body;
use crate::module::{Body, Inputs, Module, ModuleError, SharedSnapshot};
use crate::registry::BuildContext;
use lida_core::{Component, InvalidConfig, SmsCycle, Stamp};
use lida_graph::Instance;
use lida_sms::{SensoryMotorSystem, SmsInput, SmsState};
use std::sync::Arc;

/// Builds the SMS from the agent's `[sms]` over the world's bits and commands, the CSM's
/// structures and the run's learning-rate policies.
pub(crate) fn build(
    ctx: &BuildContext<'_>,
    instance: &Instance,
) -> Result<Box<dyn Module>, InvalidConfig> {
    let commands: Vec<&str> = ctx.commands.iter().map(String::as_str).collect();
    let config = ctx.params(instance, "sms", &ctx.agent.sms)?;
    let sms = SensoryMotorSystem::new(
        &config,
        &ctx.layout,
        &ctx.structures,
        &commands,
        ctx.policies,
        ctx.seed,
    )?;
    Ok(Box::new(sms))
}

impl Module for SensoryMotorSystem {
    fn start_trial(&mut self, trial: u32) {
        Component::start_trial(self, trial);
    }

    fn process(
        &mut self,
        stamp: &Stamp,
        inputs: &Inputs<'_>,
        out: &mut Vec<Body>,
    ) -> Result<(), ModuleError> {
        let dorsal = expect_body!(inputs, 0, Data);
        let broadcast = expect_body!(inputs, 1, Broadcast);
        let behaviour = expect_body!(inputs, 2, Behaviour);
        let output = Component::process(
            self,
            SmsInput {
                stamp,
                dorsal,
                broadcast: broadcast.as_ref(),
                broadcast_stamp: inputs.stamp(1).unwrap_or(stamp),
                behaviour: behaviour.as_ref(),
            },
        )?;
        out.push(Body::Sms(Box::new(SmsCycle {
            broadcast: broadcast.is_some(),
            codelet: broadcast.as_ref().map(|b| b.codelet.clone()),
            command: output.command,
            reward: output.reward,
        })));
        Ok(())
    }

    fn snapshot(&self) -> Result<Option<SharedSnapshot>, serde_json::Error> {
        Ok(Some(Arc::new(self.checkpoint()?)))
    }

    fn restore(&mut self, state: &ModuleState) -> Result<(), CheckpointError> {
        let state: SmsState = state.parse().map_err(|source| CheckpointError::Json {
            component: "sms".into(),
            source,
        })?;
        SensoryMotorSystem::restore(self, &state)?;
        Ok(())
    }

    fn sms(&mut self) -> Option<&mut SensoryMotorSystem> {
        Some(self)
    }
}
