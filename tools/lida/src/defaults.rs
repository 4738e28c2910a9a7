//! Where the shipped configs are: relative to the working directory when run from a checkout,
//! else next to the sources this binary was built from.

use std::path::PathBuf;

/// The paper's six conditions, in the order of the paper's Table 1 (bottom to top).
pub const CONDITIONS: [&str; 6] = [
    "random",
    "handcoded",
    "constant_0.1",
    "constant_0.5",
    "constant_0.9",
    "dynamic",
];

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
