//! Parameter sweeps: `lida sweep SWEEP.toml`.
//!
//! A sweep file ([`spec`]) names agents, worlds, seeds, the protocol (trials, steps) and
//! `[[axis]]` entries, each a path into the agent (`agent:sms.initial_q`) or the world
//! (`world:box.*.mass`) with its values, plus optional extra `[[cell]]`s (controls). The grid
//! ([`grid`]) is agents × worlds × the product of the axes, then the extra cells; every cell
//! is loaded with its overrides and validated by [`prepare`] before anything runs, and an
//! error names the sweep file's line. Each (cell, seed) runs in process ([`measure`]) and its
//! results go to SQLite ([`db`]) in one transaction, so a sweep resumes where it stopped.
//!
//! A sweep splits into shards ([`shard`]: `--shard i/N`) whose databases [`merge`] joins.
//!
//! This crate does not schedule the runs: the `lida` command runs them on a thread pool or
//! hands them to workers over Zenoh.

// Config errors happen once, at start-up, and carry file, line and field.
#![allow(clippy::result_large_err)]

pub mod db;
pub mod grid;
pub mod measure;
pub mod merge;
pub mod remote;
pub mod shard;
pub mod spec;

pub use db::{CellMeans, DbError, ResultsDb};
pub use grid::{CellSpec, Target};
pub use measure::{FsmTrial, RunOutcome, RunPlan, run_graph, run_one};
pub use merge::Merged;
pub use shard::Shard;
pub use spec::{SweepFile, SweepSpec};

use lida_config::{ConfigError, Loaded};
use lida_core::config::{AgentConfig, WorldConfig};
use lida_graph::Graph;
use lida_runtime::RunError;
use std::path::{Path, PathBuf};

/// How a file named in a sweep file becomes a file to read, and how errors show it.
pub trait Resolve {
    /// The file to read for `written` (as in the sweep file), whose directory is `dir`.
    fn resolve(&self, written: &str, dir: &Path) -> PathBuf;
    /// A config error as shown to the user (e.g. a private directory renamed).
    fn shown(&self, error: ConfigError) -> ConfigError {
        error
    }
}

/// Files relative to the sweep file, nothing else.
pub struct Relative;

impl Resolve for Relative {
    fn resolve(&self, written: &str, dir: &Path) -> PathBuf {
        dir.join(written)
    }
}

/// A cell loaded and validated, ready to run.
#[derive(Clone, Debug)]
pub struct PreparedCell {
    /// The cell as the grid gives it.
    pub spec: CellSpec,
    /// Its agent, overrides applied.
    pub agent: AgentConfig,
    /// Its world, overrides applied.
    pub world: WorldConfig,
    /// Its graph, when it names one (none: the paper's, built in).
    pub graph: Option<Graph>,
    /// FNV-1a 64 of the canonical JSON of agent, world (and graph, if it names one), 16 hex
    /// digits.
    pub config_hash: String,
}

impl PreparedCell {
    /// Runs the cell for `seed` under `plan`, in process.
    pub fn run(&self, plan: RunPlan, seed: u64) -> Result<RunOutcome, RunError> {
        let graph = self.graph.as_ref();
        run_graph(&self.agent, &self.world, graph, plan, self.spec.cell, seed)
    }

    /// Its graph as a self-contained graph file (what a worker gets).
    pub fn graph_text(&self) -> Option<String> {
        self.graph.as_ref().map(Graph::to_toml)
    }
}

/// Loads and validates every cell of `file`; the first error names the sweep file's line (of
/// the axis or cell entry whose override it is about, else of the cell's agent) and holds the
/// config's own error.
pub fn prepare(file: &SweepFile, resolve: &impl Resolve) -> Result<Vec<PreparedCell>, ConfigError> {
    let seeds = file.spec.seeds.get_ref().list();
    let mut sorted = seeds.clone();
    sorted.sort_unstable();
    sorted.dedup();
    if sorted.len() != seeds.len()
        || seeds.is_empty()
        || sorted.iter().any(|&s| s > i64::MAX as u64)
    {
        return Err(file.error_at(
            file.spec.seeds.span().start,
            "seeds",
            "the seeds must be distinct, at least one, each below 2^63",
        ));
    }
    grid::cells(file)?
        .into_iter()
        .map(|spec| prepare_cell(file, resolve, spec))
        .collect()
}

fn prepare_cell(
    file: &SweepFile,
    resolve: &impl Resolve,
    spec: CellSpec,
) -> Result<PreparedCell, ConfigError> {
    let within = |e: ConfigError| cell_error(file, &spec, resolve.shown(e));
    let world_file = resolve.resolve(&spec.world, file.dir());
    let world = lida_config::load_world_with(&world_file, &spec.overrides_of(Target::World))
        .map_err(within)?;
    lida_config::validate_world(&world).map_err(within)?;
    let agent_file = resolve.resolve(&spec.agent, file.dir());
    let agent = lida_config::load_agent_with(&agent_file, &spec.overrides_of(Target::Agent))
        .map_err(within)?;
    lida_config::validate_agent(&agent, &world.config).map_err(within)?;
    let graph = match &spec.graph {
        None => None,
        Some(written) => {
            let graph = load_cell_graph(file, resolve, &spec, written)?;
            lida_config::validate_agent_graph(&agent, &graph.config).map_err(within)?;
            lida_runtime::registry::check_params(&agent, &world.config, &graph).map_err(within)?;
            Some(graph.config)
        }
    };
    let config_hash = config_hash_of(&agent.config, &world.config, graph.as_ref());
    Ok(PreparedCell {
        spec,
        agent: agent.config,
        world: world.config,
        graph,
        config_hash,
    })
}

/// The graph a cell names: a shipped graph by name, or a file relative to the sweep file;
/// errors at the sweep file's line that names it. A sweep runs its cells in process, so a
/// graph with an external component is refused.
fn load_cell_graph(
    file: &SweepFile,
    resolve: &impl Resolve,
    spec: &CellSpec,
    written: &str,
) -> Result<Loaded<Graph>, ConfigError> {
    let at = |message: String| {
        let message = format!("cell `{}`: {message}", spec.label);
        file.error_at(spec.graph_offset, "graph", message)
    };
    let loaded = if lida_config::is_graph_name(written) {
        lida_config::shipped_graph(written).ok_or_else(|| {
            let names = lida_config::graph_compose::SHIPPED.iter().map(|(n, _)| *n);
            let mut e = at(format!(
                "no shipped graph `{written}` (shipped: {}; a path ends in .toml)",
                names.clone().collect::<Vec<_>>().join(", ")
            ));
            e.suggestion = lida_config::did_you_mean(written, names);
            e
        })?
    } else {
        lida_config::load_graph(resolve.resolve(written, file.dir()))
    };
    let loaded = loaded.map_err(|e| at(resolve.shown(e).to_string()))?;
    if let Some((external, _)) = loaded.config.externals().next() {
        return Err(at(format!(
            "graph `{written}`: component `{}` is external; a sweep runs its cells in \
             process, so their graphs hold built-in components only (run an external with \
             `lida run --graph` or `lida launch`)",
            external.name
        )));
    }
    Ok(loaded)
}

/// A config error of a cell, located at the sweep file's entry it is most likely about.
fn cell_error(file: &SweepFile, cell: &CellSpec, error: ConfigError) -> ConfigError {
    let field = error.field.as_deref().unwrap_or("");
    let about = cell.overrides.iter().find(|o| {
        same_path(&o.set.path, field) || o.set.path.starts_with(field) && !field.is_empty()
    });
    let offset = about.map_or(cell.offset, |o| o.offset);
    let what = about.map_or_else(|| "agent".to_owned(), |o| o.written.clone());
    file.error_at(offset, &what, format!("cell `{}`: {error}", cell.label))
}

/// Whether an override path (`box.*.mass`, `box.b1.mass`) and an error's field
/// (`box[0].mass`) name the same place, up to the array elements, or the field lies below it.
fn same_path(path: &str, field: &str) -> bool {
    let field = field.replace('[', ".").replace(']', "");
    let (a, b): (Vec<&str>, Vec<&str>) = (path.split('.').collect(), field.split('.').collect());
    a.len() <= b.len()
        && a.iter()
            .zip(&b)
            .all(|(x, y)| x == y || *x == "*" || y.parse::<usize>().is_ok())
}

/// FNV-1a 64 over the canonical JSON (keys sorted) of `agent` and `world`: stable across
/// builds and Rust versions, unlike `std::hash`.
pub fn config_hash(agent: &AgentConfig, world: &WorldConfig) -> String {
    config_hash_of(agent, world, None)
}

/// [`config_hash`], with the graph's file text ([`Graph::to_toml`]) when a cell names one
/// (without one, the hash is the one cells had before sweeps took graphs).
pub fn config_hash_of(agent: &AgentConfig, world: &WorldConfig, graph: Option<&Graph>) -> String {
    let canonical = match graph {
        None => serde_json::json!({ "agent": agent, "world": world }),
        Some(g) => serde_json::json!({ "agent": agent, "world": world, "graph": g.to_toml() }),
    }
    .to_string();
    format!("{:016x}", fnv1a64(canonical.as_bytes()))
}

/// The 64-bit FNV-1a hash of `bytes`.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a64_matches_the_reference_vectors() {
        assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x8594_4171_f739_67e8);
    }

    #[test]
    fn override_paths_match_the_fields_of_their_errors() {
        assert!(same_path("box.*.mass", "box[2].mass"));
        assert!(same_path("box.b1.mass", "box[0].mass"));
        assert!(same_path("sms.initial_q", "sms.initial_q"));
        assert!(!same_path("sms.initial_q", "sms.gamma"));
        assert!(!same_path("sms.learning_rate.params.theta", "sms"));
    }
}
