//! Action Selection in the registry: Procedural Memory's candidates in, the selected
//! behaviour (or `null`) out.

use crate::expect_body;
use crate::module::{Body, Inputs, Module, ModuleError};
use crate::registry::BuildContext;
use lida_action::ActionSelection;
use lida_core::{Component, InvalidConfig, Stamp};
use lida_graph::Instance;

/// Builds Action Selection from the agent's `[action_selection]`.
pub(crate) fn build(
    ctx: &BuildContext<'_>,
    instance: &Instance,
) -> Result<Box<dyn Module>, InvalidConfig> {
    let config = ctx.params(instance, "action_selection", &ctx.agent.action_selection)?;
    Ok(Box::new(ActionSelection::new(&config)?))
}

impl Module for ActionSelection {
    fn start_trial(&mut self, trial: u32) {
        Component::start_trial(self, trial);
    }

    fn process(
        &mut self,
        _: &Stamp,
        inputs: &Inputs<'_>,
        out: &mut Vec<Body>,
    ) -> Result<(), ModuleError> {
        let candidates = expect_body!(inputs, 0, Behaviours);
        out.push(Body::Behaviour(Component::process(self, candidates)));
        Ok(())
    }
}
