//! The Global Workspace in the registry: every coalition of the cycle in (fan-in, in the
//! graph's order), the winner's broadcast (or `null`) out. It keeps its count of broadcasts
//! across trials.

use crate::checkpoint::{CheckpointError, ModuleState};
use crate::module::{Body, Inputs, Module, ModuleError, SharedSnapshot};
use crate::registry::BuildContext;
use lida_core::{Component, InvalidConfig, Stamp};
use lida_graph::Instance;
use lida_perception::GlobalWorkspace;
use std::sync::Arc;

/// Builds the workspace from the agent's `[global_workspace]`.
pub(crate) fn build(
    ctx: &BuildContext<'_>,
    instance: &Instance,
) -> Result<Box<dyn Module>, InvalidConfig> {
    let config = ctx.params(instance, "global_workspace", &ctx.agent.global_workspace)?;
    Ok(Box::new(GlobalWorkspace::new(&config)?))
}

impl Module for GlobalWorkspace {
    fn start_trial(&mut self, trial: u32) {
        Component::start_trial(self, trial);
    }

    fn process(
        &mut self,
        _: &Stamp,
        inputs: &Inputs<'_>,
        out: &mut Vec<Body>,
    ) -> Result<(), ModuleError> {
        let mut wrong = None;
        let coalitions = inputs.all(0).filter_map(|b| match b {
            Body::Coalition(c) => c.as_ref(),
            _ => {
                wrong = Some(ModuleError::WrongType { port: 0 });
                None
            }
        });
        let broadcast = self.compete(coalitions);
        if let Some(e) = wrong {
            return Err(e);
        }
        out.push(Body::Broadcast(broadcast));
        Ok(())
    }

    fn snapshot(&self) -> Result<Option<SharedSnapshot>, serde_json::Error> {
        Ok(Some(Arc::new(self.broadcasts())))
    }

    fn restore(&mut self, state: &ModuleState) -> Result<(), CheckpointError> {
        let broadcasts = state.parse().map_err(|source| CheckpointError::Json {
            component: "global_workspace".into(),
            source,
        })?;
        self.set_broadcasts(broadcasts);
        Ok(())
    }
}
