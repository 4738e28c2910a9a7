//! Where the shipped configs are: relative to the working directory when run from a checkout,
//! else next to the sources this binary was built from.

use std::path::PathBuf;

/// The paper's six conditions, in the order `lida experiment` runs them.
pub fn conditions() -> impl Iterator<Item = &'static str> {
    lida_experiment::PAPER_TABLE1.iter().map(|&(name, _)| name)
}

fn shipped(relative: &str) -> PathBuf {
    let here = PathBuf::from(relative);
    if here.exists() {
        return here;
    }
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(relative)
}

/// The paper's arena.
pub fn world() -> PathBuf {
    shipped("world_configs/paper_arena.toml")
}

/// The agent file of a paper condition.
pub fn condition(name: &str) -> PathBuf {
    shipped(&format!("agent_configs/{name}.toml"))
}
