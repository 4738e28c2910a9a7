//! Sensory Memory in the registry: the environment's frame in, its bits out.

use crate::expect_body;
use crate::module::{Body, Inputs, Module, ModuleError};
use crate::registry::BuildContext;
use lida_core::{Component, InvalidConfig, Stamp};
use lida_graph::Instance;
use lida_perception::SensoryMemory;

/// Builds Sensory Memory (it has no parameters).
pub(crate) fn build(_: &BuildContext<'_>, _: &Instance) -> Result<Box<dyn Module>, InvalidConfig> {
    Ok(Box::new(SensoryMemory::new()))
}

impl Module for SensoryMemory {
    fn start_trial(&mut self, trial: u32) {
        Component::start_trial(self, trial);
    }

    fn process(
        &mut self,
        _: &Stamp,
        inputs: &Inputs<'_>,
        out: &mut Vec<Body>,
    ) -> Result<(), ModuleError> {
        let frame = expect_body!(inputs, 0, Frame);
        out.push(Body::Data(Component::process(self, frame)));
        Ok(())
    }
}
