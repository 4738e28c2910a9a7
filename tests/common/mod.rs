//! Helpers shared by the end-to-end tests: the shipped configs.

#![allow(dead_code)]

use lida_core::config::{AgentConfig, WorldConfig};
use std::path::PathBuf;

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The paper's arena, validated.
pub fn paper_world() -> WorldConfig {
    let world = lida_config::load_world(root().join("world_configs/paper_arena.toml")).unwrap();
    lida_config::validate_world(&world).unwrap();
    world.config
}

/// A shipped agent condition (`dynamic`, `random`, ...), validated against the paper's arena.
pub fn condition(name: &str) -> AgentConfig {
    let agent = lida_config::load_agent(root().join(format!("agent_configs/{name}.toml"))).unwrap();
    lida_config::validate_agent(&agent, &paper_world()).unwrap();
    agent.config
}
