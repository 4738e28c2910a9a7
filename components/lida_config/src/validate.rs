//! The validation pass: every value checked once, every cross reference resolved.

use crate::modules::AgentModules;
use crate::{ConfigError, Loaded};
use lida_core::InvalidConfig;
pub use lida_core::config::check_world;
use lida_core::config::{AgentConfig, WorldConfig};

/// Validates an agent against the world it will live in, by building its modules.
pub fn validate_agent(agent: &Loaded<AgentConfig>, world: &WorldConfig) -> Result<(), ConfigError> {
    AgentModules::build(&agent.config, world, 0)
        .map(drop)
        .map_err(|e| agent.locate(&e))
}

/// Validates a world against the world schema (`lida_core::config::schema`) and the rules
/// that tie its fields together ([`check_world`]).
pub fn validate_world(world: &Loaded<WorldConfig>) -> Result<(), ConfigError> {
    check_world(&world.config).map_err(|e| world.locate(&e))
}

/// Checks that an agent whose learning-rate policy (or a switch's) is `remote` runs on a graph
/// with an external component to serve it: without one, every update would fail.
pub fn validate_agent_graph(
    agent: &Loaded<AgentConfig>,
    graph: &lida_graph::Graph,
) -> Result<(), ConfigError> {
    if graph.externals().next().is_some() {
        return Ok(());
    }
    let sms = &agent.config.sms;
    let remote = std::iter::once(("sms.learning_rate".to_owned(), sms.learning_rate.as_ref()))
        .chain(sms.switch.iter().enumerate().map(|(i, s)| {
            (
                format!("sms.switch[{i}].learning_rate"),
                Some(&s.learning_rate),
            )
        }))
        .find(|(_, lr)| lr.is_some_and(|lr| lr.policy == "remote"));
    match remote {
        Some((path, _)) => Err(agent.locate(&InvalidConfig::new(
            format!("{path}.policy"),
            "a remote policy needs its server, an external component of the graph: run with \
             --graph G.toml that declares it (e.g. agent_configs/graphs/python_policy.toml)",
        ))),
        None => Ok(()),
    }
}
