//! The attention codelet in the registry: the CSM's situation in, its coalition (or `null`)
//! out.

use crate::expect_body;
use crate::module::{Body, Inputs, Module, ModuleError};
use crate::registry::BuildContext;
use lida_core::{Component, InvalidConfig, Stamp};
use lida_graph::Instance;
use lida_perception::AttentionCodelet;

/// Builds the codelet `instance` (the name its coalitions carry) from the agent's
/// `[attention]` and the instance's params over it.
pub(crate) fn build(
    ctx: &BuildContext<'_>,
    instance: &Instance,
) -> Result<Box<dyn Module>, InvalidConfig> {
    let config = ctx.params(instance, "attention", &ctx.agent.attention)?;
    let codelet = AttentionCodelet::named(&instance.name, &config, &ctx.structures)?;
    Ok(Box::new(codelet))
}

impl Module for AttentionCodelet {
    fn start_trial(&mut self, trial: u32) {
        Component::start_trial(self, trial);
    }

    fn process(
        &mut self,
        _: &Stamp,
        inputs: &Inputs<'_>,
        out: &mut Vec<Body>,
    ) -> Result<(), ModuleError> {
        let situation = expect_body!(inputs, 0, Situation);
        out.push(Body::Coalition(Component::process(self, situation)));
        Ok(())
    }
}
