//! Procedural Memory in the registry: the broadcast in, the behaviours its schemes
//! instantiate out (none without a broadcast).

use crate::expect_body;
use crate::module::{Body, Inputs, Module, ModuleError};
use crate::registry::BuildContext;
use lida_action::ProceduralMemory;
use lida_core::{Component, InvalidConfig, Stamp};
use lida_graph::Instance;

/// Builds Procedural Memory from the agent's `[procedural_memory]` over the world's bits and
/// the CSM's structures.
pub(crate) fn build(
    ctx: &BuildContext<'_>,
    instance: &Instance,
) -> Result<Box<dyn Module>, InvalidConfig> {
    let config = ctx.params(instance, "procedural_memory", &ctx.agent.procedural_memory)?;
    let pm = ProceduralMemory::new(&config, &ctx.layout, &ctx.structures)?;
    Ok(Box::new(pm))
}

impl Module for ProceduralMemory {
    fn start_trial(&mut self, trial: u32) {
        Component::start_trial(self, trial);
    }

    fn process(
        &mut self,
        _: &Stamp,
        inputs: &Inputs<'_>,
        out: &mut Vec<Body>,
    ) -> Result<(), ModuleError> {
        let broadcast = expect_body!(inputs, 0, Broadcast);
        let behaviours = broadcast
            .as_ref()
            .map(|b| Component::process(self, b))
            .unwrap_or_default();
        out.push(Body::Behaviours(behaviours));
        Ok(())
    }
}
