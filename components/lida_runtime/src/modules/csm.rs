//! The Current Situational Model in the registry: PAM's percept in, the situation its
//! structure-building codelets built out.

use crate::expect_body;
use crate::module::{Body, Inputs, Module, ModuleError};
use crate::registry::BuildContext;
use lida_core::{Component, InvalidConfig, Stamp};
use lida_graph::Instance;
use lida_perception::CurrentSituationalModel;

/// Builds the CSM from the agent's `[perception]` over the world's bit layout.
pub(crate) fn build(
    ctx: &BuildContext<'_>,
    instance: &Instance,
) -> Result<Box<dyn Module>, InvalidConfig> {
    let config = ctx.params(instance, "perception", &ctx.agent.perception)?;
    let csm = CurrentSituationalModel::new(&config, &ctx.layout)?;
    Ok(Box::new(csm))
}

impl Module for CurrentSituationalModel {
    fn start_trial(&mut self, trial: u32) {
        Component::start_trial(self, trial);
    }

    fn process(
        &mut self,
        _: &Stamp,
        inputs: &Inputs<'_>,
        out: &mut Vec<Body>,
    ) -> Result<(), ModuleError> {
        let percept = expect_body!(inputs, 0, Percept);
        out.push(Body::Situation(Component::process(self, percept)));
        Ok(())
    }
}
