//! Helpers shared by the end-to-end tests: the shipped configs, and the corpus files' headers.

#![allow(dead_code)]

use lida_core::config::{AgentConfig, WorldConfig};
use std::path::{Path, PathBuf};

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

/// The `.toml` files of `dir`, sorted.
pub fn toml_files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    files
}

/// The value of a corpus file's `# key: value` header line.
pub fn header(text: &str, key: &str) -> Option<String> {
    text.lines()
        .filter_map(|l| l.strip_prefix(&format!("# {key}:")))
        .map(|v| v.trim().to_owned())
        .next()
}
