//! Feature detectors and PAM in the registry: Sensory Memory's bits in, the percept out.

use crate::expect_body;
use crate::module::{Body, Inputs, Module, ModuleError};
use crate::registry::BuildContext;
use lida_core::{Component, InvalidConfig, Stamp};
use lida_graph::Instance;
use lida_perception::Pam;

/// Builds PAM from the agent's `[perception]`, one node per bit of the world's sensors.
pub(crate) fn build(
    ctx: &BuildContext<'_>,
    instance: &Instance,
) -> Result<Box<dyn Module>, InvalidConfig> {
    let config = ctx.params(instance, "perception", &ctx.agent.perception)?;
    Ok(Box::new(Pam::new(&config, ctx.layout.len())?))
}

impl Module for Pam {
    fn start_trial(&mut self, trial: u32) {
        Component::start_trial(self, trial);
    }

    fn process(
        &mut self,
        _: &Stamp,
        inputs: &Inputs<'_>,
        out: &mut Vec<Body>,
    ) -> Result<(), ModuleError> {
        let data = expect_body!(inputs, 0, Data);
        out.push(Body::Percept(Component::process(self, data)));
        Ok(())
    }
}
