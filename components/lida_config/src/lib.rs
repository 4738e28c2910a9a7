//! Configuration loading: parse, then validate, then use.
//!
//! 1. [`load_agent`] / [`load_world`] / [`load_placement`] read a TOML file; an agent or a world
//!    file may say `extends = "base.toml"` (relative to itself) and then states only what
//!    differs: its tables are merged over the base's, key by key; any other value (arrays
//!    included, so `[[box]]` and `[[event]]` too) replaces the base's.
//! 2. The merged document is deserialized into the typed config (unknown keys, wrong types and
//!    missing fields are errors naming the field).
//! 3. [`validate_world`] and [`validate_agent`] check every value and cross reference by building
//!    the modules once, [`validate_placement`] checks a placement against the graph's component
//!    names; what passes is used downstream without further checks.
//!
//! [`load_agent_with`] and [`load_world_with`] set [`Override`]s in the merged table between 1
//! and 2 (a sweep's axes).
//!
//! Every error is a [`ConfigError`] naming the file, the line and the field.

// Config errors happen once, at start-up, and carry file, line and field: boxing them buys
// nothing but indirection.
#![allow(clippy::result_large_err)]

mod error;
mod graph;
pub mod graph_compose;
mod locate;
mod located;
mod merge;
mod modules;
mod overrides;
mod placement;
mod scripts;
pub mod shipped;
mod validate;

pub use error::{ConfigError, did_you_mean};
pub use graph::{
    DEFAULT_GRAPH, default_graph, external_schema, graph_or_default, is_graph_name, load_graph,
    parse_graph, shipped_graph, unread_outputs,
};
pub use located::LocatedFile;
pub use modules::{AgentModules, check_behaviour, layout_of};
pub use overrides::Override;
pub use placement::{
    HostConfig, LOCAL_HOST, MANUAL_HOST, MAX_SPIN_US, PlacementConfig, ProcessGroup, RecorderCore,
    Transport, check_placement, check_placement_with, load_placement, validate_placement,
};
pub use validate::{check_world, validate_agent, validate_agent_graph, validate_world};

use lida_core::config::{AgentConfig, WorldConfig};
use serde::de::DeserializeOwned;
use std::path::{Path, PathBuf};

/// A source file read for a config.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SourceFile {
    /// Where it was read from.
    pub path: PathBuf,
    /// Its text.
    pub text: String,
}

/// A parsed config with the files it came from (the file named first, then its bases).
#[derive(Clone, Debug, PartialEq)]
pub struct Loaded<T> {
    /// The typed config.
    pub config: T,
    /// The files, most derived first.
    pub sources: Vec<SourceFile>,
    /// A composed graph's components: which file wrote each, as which of its own (empty for
    /// other configs).
    pub origins: graph_compose::Origins,
}

impl<T> Loaded<T> {
    /// Turns a module's complaint about a field into an error located in the sources (for a
    /// composed graph, in the file that wrote the component's field).
    pub fn locate(&self, invalid: &lida_core::InvalidConfig) -> ConfigError {
        if self.origins.is_empty() {
            locate::locate_invalid(&self.sources, invalid)
        } else {
            graph_compose::locate(&self.sources, &self.origins, invalid)
        }
    }

    /// The file named on the command line.
    pub fn path(&self) -> &Path {
        &self.sources[0].path
    }
}

/// Loads and parses an agent file (following `extends`), and reads the learning-rate scripts it
/// names (relative to the file that names each), checking their syntax. Does not validate
/// cross references: see [`validate_agent`].
pub fn load_agent(path: impl AsRef<Path>) -> Result<Loaded<AgentConfig>, ConfigError> {
    load_agent_with(path, &[])
}

/// [`load_agent`] with `overrides` set in the merged table before it is deserialized, so each
/// overridden value is parsed and checked like one in the file (see [`Override`]).
pub fn load_agent_with(
    path: impl AsRef<Path>,
    overrides: &[Override],
) -> Result<Loaded<AgentConfig>, ConfigError> {
    let mut agent = load(path.as_ref(), true, overrides)?;
    scripts::read_scripts(&mut agent)?;
    Ok(agent)
}

/// Loads and parses a world file (following `extends`: a changing world is usually the
/// paper's arena and its `[[event]]`s or `[[regime]]`s).
pub fn load_world(path: impl AsRef<Path>) -> Result<Loaded<WorldConfig>, ConfigError> {
    load_world_with(path, &[])
}

/// [`load_world`] with `overrides` set in the table before it is deserialized.
pub fn load_world_with(
    path: impl AsRef<Path>,
    overrides: &[Override],
) -> Result<Loaded<WorldConfig>, ConfigError> {
    load(path.as_ref(), true, overrides)
}

/// Loads, parses and validates an agent and a world together.
pub fn load_pair(
    agent: impl AsRef<Path>,
    world: impl AsRef<Path>,
) -> Result<(Loaded<AgentConfig>, Loaded<WorldConfig>), ConfigError> {
    let world = load_world(world)?;
    validate_world(&world)?;
    let agent = load_agent(agent)?;
    validate_agent(&agent, &world.config)?;
    Ok((agent, world))
}

fn load<T: DeserializeOwned>(
    path: &Path,
    allow_extends: bool,
    overrides: &[Override],
) -> Result<Loaded<T>, ConfigError> {
    let (mut table, sources) = merge::read_merged(path, allow_extends)?;
    overrides::apply(&mut table, overrides, path)?;
    let config = serde_path_to_error::deserialize(toml::Value::Table(table))
        .map_err(|e| locate::locate_serde(&sources, &e))?;
    Ok(Loaded {
        config,
        sources,
        origins: Vec::new(),
    })
}
