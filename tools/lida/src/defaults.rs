//! The shipped configs (and sweep files), built into the binary. A shipped name (`agent_configs/dynamic.toml`,
//! `world_configs/paper_arena.toml`) means the file of that name in the working directory when
//! there is one, else the copy built in: written, with the rest of the shipped files, to a
//! private directory that lives as long as the command, so that `extends` and error locations
//! work as for any file. Errors name such a file `<built-in>/agent_configs/...`.

use anyhow::{Context, Result};
use lida_config::{ConfigError, Loaded};
use lida_core::config::{AgentConfig, WorldConfig};
use std::cell::OnceCell;
use std::path::{Path, PathBuf};

/// What errors put in place of the private directory the built-in files are written to
/// (gcc's and clang's name for what no file holds).
const SHOWN_DIR: &str = lida_config::shipped::BUILT_IN_DIR;

/// The paper's six conditions, in the order `lida experiment` runs them.
pub fn conditions() -> impl Iterator<Item = &'static str> {
    lida_experiment::PAPER_TABLE1.iter().map(|&(name, _)| name)
}

/// The paper's arena.
pub fn world() -> PathBuf {
    PathBuf::from("world_configs/paper_arena.toml")
}

/// The agent file of a paper condition.
pub fn condition(name: &str) -> PathBuf {
    PathBuf::from(format!("agent_configs/{name}.toml"))
}

/// The shipped name `path` is, if it is one.
fn shipped_name(path: &Path) -> Option<&'static str> {
    let path = path.strip_prefix(".").unwrap_or(path);
    lida_config::shipped::FILES
        .iter()
        .map(|&(name, _)| name)
        .find(|name| Path::new(name) == path)
}

/// Where this command reads its configs: the paths given, or for a shipped name absent from
/// the working directory the built-in copy. Dropping it removes the built-in copies: keep it
/// while anything (child processes too) may read them.
#[derive(Default)]
pub struct Configs {
    built_in: OnceCell<tempfile::TempDir>,
}

impl Configs {
    /// The file to read for `path`: `path` itself, unless it is a shipped name and no such
    /// file exists, then the built-in copy.
    pub fn resolve(&self, path: &Path) -> Result<PathBuf> {
        let Some(name) = shipped_name(path).filter(|_| !path.exists()) else {
            return Ok(path.to_path_buf());
        };
        tracing::info!("{name}: not in the working directory, using the built-in copy");
        Ok(self.dir()?.join(name))
    }

    /// The directory holding the built-in files, written on first use.
    fn dir(&self) -> Result<&Path> {
        if let Some(dir) = self.built_in.get() {
            return Ok(dir.path());
        }
        let dir = tempfile::Builder::new()
            .prefix("lida-configs-")
            .tempdir()
            .context("creating a directory for the built-in configs")?;
        for (name, text) in lida_config::shipped::FILES {
            let file = dir.path().join(name);
            if let Some(parent) = file.parent() {
                std::fs::create_dir_all(parent)
                    .with_context(|| format!("creating {}", parent.display()))?;
            }
            std::fs::write(&file, text).with_context(|| format!("writing {}", file.display()))?;
        }
        Ok(self.built_in.get_or_init(|| dir).path())
    }

    /// A config error with a built-in file named `<built-in>/<shipped name>`, not by the
    /// private directory it was read from.
    pub fn shown(&self, mut error: ConfigError) -> ConfigError {
        if let Some(dir) = self.built_in.get()
            && let Ok(name) = error.file.strip_prefix(dir.path())
        {
            error.file = Path::new(SHOWN_DIR).join(name);
        }
        error
    }

    /// [`lida_config::load_agent`] of the file `path` resolves to.
    pub fn load_agent(&self, path: &Path) -> Result<Loaded<AgentConfig>> {
        let file = self.resolve(path)?;
        Ok(lida_config::load_agent(file).map_err(|e| self.shown(e))?)
    }

    /// [`lida_config::load_world`] of the file `path` resolves to.
    pub fn load_world(&self, path: &Path) -> Result<Loaded<WorldConfig>> {
        let file = self.resolve(path)?;
        Ok(lida_config::load_world(file).map_err(|e| self.shown(e))?)
    }

    /// [`lida_config::load_pair`] of the files `agent` and `world` resolve to.
    pub fn load_pair(
        &self,
        agent: &Path,
        world: &Path,
    ) -> Result<(Loaded<AgentConfig>, Loaded<WorldConfig>)> {
        let (agent, world) = (self.resolve(agent)?, self.resolve(world)?);
        Ok(lida_config::load_pair(agent, world).map_err(|e| self.shown(e))?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The checkout this binary is built from (tests only: the binary never looks there).
    fn checkout() -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
    }

    #[test]
    fn every_shipped_file_is_built_in_as_it_is() {
        let mut shipped = Vec::new();
        for (dir, ext) in [
            ("agent_configs", ".toml"),
            ("world_configs", ".toml"),
            ("agent_configs/policies", ".rhai"),
            ("experiments", ".toml"),
        ] {
            for entry in std::fs::read_dir(checkout().join(dir)).unwrap() {
                let name = entry.unwrap().file_name().into_string().unwrap();
                if name.ends_with(ext) {
                    shipped.push(format!("{dir}/{name}"));
                }
            }
        }
        shipped.sort();
        let mut built_in: Vec<String> = lida_config::shipped::FILES
            .iter()
            .map(|(n, _)| n.to_string())
            .collect();
        built_in.sort();
        assert_eq!(built_in, shipped);
        for (name, text) in lida_config::shipped::FILES {
            assert_eq!(
                &std::fs::read_to_string(checkout().join(name)).unwrap(),
                text
            );
        }
        for name in conditions() {
            assert!(shipped_name(&condition(name)).is_some(), "{name}");
        }
        assert!(shipped_name(&world()).is_some());
    }

    #[test]
    fn a_shipped_name_absent_here_loads_the_built_in_copy_and_its_base() {
        let configs = Configs::default();
        // The test's working directory is the crate's: no `agent_configs/` there.
        let path = Path::new("./agent_configs/dynamic.toml");
        assert!(!path.exists());
        let agent = configs.load_agent(path).unwrap();
        assert_eq!(agent.sources.len(), 2, "dynamic.toml extends base.toml");
        assert!(agent.sources[1].path.ends_with("agent_configs/base.toml"));
        let mut error = ConfigError::file(agent.sources[1].path.clone(), "bad");
        error = configs.shown(error);
        assert_eq!(error.to_string(), "<built-in>/agent_configs/base.toml: bad");
        let other = Path::new("agent_configs/mine.toml");
        assert_eq!(configs.resolve(other).unwrap(), other);
    }
}
