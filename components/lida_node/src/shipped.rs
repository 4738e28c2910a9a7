//! A run shipped to a node that the launcher starts on another host (over ssh): one JSON line
//! on the node's standard input, holding everything the node would otherwise read from files
//! (the agent merged over its bases with its scripts read in, the world, the graph's files and
//! the Zenoh config with its credentials). Nothing has to exist at the same path there, and no
//! secret goes on a command line. After that line the standard input stays open: its end
//! means the ssh session closed, and the node exits (`lida node --run-stdin`). The process of
//! an external component is also given the files its command names (`shipped_external.rs`).

use lida_core::config::{AgentConfig, WorldConfig};
use lida_graph::{Graph, Role};
use serde::{Deserialize, Serialize};
use std::path::{Component, Path, PathBuf};

/// What a remote node is given on its standard input.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShippedRun {
    /// The agent config, merged over its bases, its scripts read in.
    pub agent: AgentConfig,
    /// The world config, merged over its bases.
    pub world: WorldConfig,
    /// The graph's files (`None`: the built-in default graph).
    pub graph: Option<ShippedFiles>,
    /// The text of the run's Zenoh config (`--zenoh-config`), credentials included.
    pub zenoh_config: Option<String>,
    /// For the process of an external component: its files and its host's `env`.
    #[serde(default)]
    pub external: Option<crate::shipped_external::ShippedExternal>,
}

/// A graph file with every file it reads (its bases, its externals' schemas), by their
/// absolute paths on the launcher's host: written again under a fresh folder there, so that
/// the relative paths between them still hold.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShippedFiles {
    /// The graph file.
    pub main: PathBuf,
    /// Every file: (absolute path, text).
    pub files: Vec<(PathBuf, String)>,
}

/// Why a shipped run could not be made or used.
#[derive(Debug, thiserror::Error)]
pub enum ShipError {
    /// A config could not be read (on the launcher's host) or parsed.
    #[error(transparent)]
    Config(#[from] Box<lida_config::ConfigError>),
    /// A file could not be read or written.
    #[error("{path}: {reason}")]
    File {
        /// Which.
        path: String,
        /// Why.
        reason: String,
    },
    /// The line on standard input is not a shipped run.
    #[error("the run on standard input: {0}")]
    Decode(String),
}

impl ShippedRun {
    /// The run of these files, read on the launcher's host; `zenoh_config` read whole.
    pub fn read(
        agent: &Path,
        world: &Path,
        graph: Option<&Path>,
        zenoh_config: Option<&Path>,
    ) -> Result<Self, ShipError> {
        let (agent, world) = lida_config::load_pair(agent, world).map_err(Box::new)?;
        let graph = graph.map(ShippedFiles::of_graph).transpose()?;
        let zenoh_config = zenoh_config.map(read_text).transpose()?;
        Ok(Self {
            agent: agent.config,
            world: world.config,
            graph,
            zenoh_config,
            external: None,
        })
    }

    /// The one line the node reads (JSON, newline-terminated).
    pub fn to_line(&self) -> String {
        let mut line = serde_json::to_string(self).unwrap_or_default();
        line.push('\n');
        line
    }

    /// The run from the node's first line of standard input.
    pub fn from_line(line: &str) -> Result<Self, ShipError> {
        serde_json::from_str(line).map_err(|e| ShipError::Decode(e.to_string()))
    }
}

fn read_text(path: &Path) -> Result<String, ShipError> {
    std::fs::read_to_string(path).map_err(|e| ShipError::File {
        path: path.display().to_string(),
        reason: e.to_string(),
    })
}

impl ShippedFiles {
    /// The graph at `path` and the files it reads.
    pub fn of_graph(path: &Path) -> Result<Self, ShipError> {
        let main = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
        let loaded = lida_config::load_graph(&main).map_err(Box::new)?;
        let mut files: Vec<(PathBuf, String)> = loaded
            .sources
            .iter()
            .map(|s| {
                (
                    normal(&std::path::absolute(&s.path).unwrap_or(s.path.clone())),
                    s.text.clone(),
                )
            })
            .collect();
        for path in schema_files(&loaded.config) {
            let path = normal(&path);
            if !files.iter().any(|(p, _)| *p == path) {
                let text = read_text(&path)?;
                files.push((path, text));
            }
        }
        Ok(Self {
            main: normal(&main),
            files,
        })
    }

    /// Writes every file under `root` at its path there and loads the graph from it.
    pub fn load(&self, root: &Path) -> Result<Graph, ShipError> {
        for (path, text) in &self.files {
            let at = rerooted(root, path);
            let error = |e: std::io::Error| ShipError::File {
                path: at.display().to_string(),
                reason: e.to_string(),
            };
            if let Some(dir) = at.parent() {
                std::fs::create_dir_all(dir).map_err(error)?;
            }
            std::fs::write(&at, text).map_err(error)?;
        }
        let graph = lida_config::load_graph(rerooted(root, &self.main)).map_err(Box::new)?;
        Ok(graph.config)
    }
}

/// The schema files of `graph`'s external components.
fn schema_files(graph: &Graph) -> Vec<PathBuf> {
    let mut files = Vec::new();
    for instance in &graph.instances {
        let Role::External(external) = &instance.role else {
            continue;
        };
        let schemas = instance.inputs.iter().map(|p| &p.schema);
        for schema in schemas
            .chain(instance.outputs.iter().map(|p| &p.schema))
            .flatten()
        {
            files.push(external.dir.join(schema));
        }
    }
    files
}

/// `path` without `.` and `..` (lexically: the files are read by these paths).
pub(crate) fn normal(path: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for part in path.components() {
        match part {
            Component::ParentDir => {
                out.pop();
            }
            Component::CurDir => {}
            other => out.push(other),
        }
    }
    out
}

/// `path` (absolute) under `root`.
pub(crate) fn rerooted(root: &Path, path: &Path) -> PathBuf {
    let relative: PathBuf = path
        .components()
        .filter(|c| matches!(c, Component::Normal(_)))
        .collect();
    root.join(relative)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn repo(path: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../..")
            .join(path)
    }

    #[test]
    fn a_shipped_run_is_the_run_of_its_files() {
        let agent = repo("agent_configs/dynamic.toml");
        let world = repo("world_configs/paper_arena.toml");
        let run = ShippedRun::read(&agent, &world, None, None).unwrap();
        let back = ShippedRun::from_line(run.to_line().trim_end()).unwrap();
        assert_eq!(back, run, "JSON round-trips every field, every f64");
        let (a, w) = lida_config::load_pair(&agent, &world).unwrap();
        assert_eq!((back.agent, back.world), (a.config, w.config));
        assert!(run.to_line().ends_with('\n') && run.to_line().lines().count() == 1);
        assert!(ShippedRun::from_line("{").is_err());
    }

    #[test]
    fn a_graph_with_schemas_loads_from_its_shipped_files_elsewhere() {
        let graph = repo("agent_configs/graphs/python_attention.toml");
        let shipped = ShippedFiles::of_graph(&graph).unwrap();
        assert_eq!(
            shipped.files.len(),
            3,
            "the graph and two schemas: {shipped:?}"
        );
        let dir = tempfile::tempdir().unwrap();
        let loaded = shipped.load(dir.path()).unwrap();
        let here = lida_config::load_graph(&graph).unwrap().config;
        let names = |g: &Graph| g.names().map(str::to_owned).collect::<Vec<_>>();
        assert_eq!(names(&loaded), names(&here));
    }

    #[test]
    fn paths_are_normalised_and_rerooted() {
        assert_eq!(normal(Path::new("/a/b/../c/./d")), PathBuf::from("/a/c/d"));
        assert_eq!(
            rerooted(Path::new("/tmp/x"), Path::new("/a/c")),
            PathBuf::from("/tmp/x/a/c")
        );
    }
}
