//! The process of an external component placed on another host: `lida node NAME`, where NAME
//! is an external of the graph, runs its command there as the launcher would on its own host,
//! with the same environment (`docs/components.md`), `LIDA_ENDPOINT` the router as the
//! launcher sees it from there.
//!
//! Started over ssh (`--run-stdin`), it is given the run on its standard input
//! ([`ShippedRun`]: the graph with its schema files, the component's files, its host's `env`,
//! the Zenoh config): it writes them under a private temporary folder (mode 0700; the Zenoh
//! config, credentials included, in a file of mode 0600 named by `LIDA_ZENOH_CONFIG`), runs
//! the command in the graph's copy there, in a process group of its own, and removes the
//! folder when the command ends. If its standard input ends first (the ssh session closed),
//! it stops the command's process group (SIGTERM, then SIGKILL after [`GRACE`]): no orphan is
//! left. The component itself also exits when the launcher's liveliness token goes, as the
//! bus asks of every component.

use crate::launcher::{LaunchError, RunEnv, spawn_external};
use crate::shipped::{ShipError, ShippedRun};
use lida_core::config::AgentConfig;
use lida_graph::Graph;
use std::path::{Path, PathBuf};
use std::process::{Child, ExitStatus};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// How long the command's processes get to stop after SIGTERM.
pub const GRACE: Duration = Duration::from_secs(2);

/// How the external component's process ended.
#[derive(Debug)]
pub enum Ended {
    /// Its command exited, with this status.
    Exited(ExitStatus),
    /// Standard input ended (the ssh session closed) and the command was stopped.
    SessionClosed,
}

/// Why an external component could not be run.
#[derive(Debug, thiserror::Error)]
pub enum ExternalNodeError {
    /// The shipped files could not be written or loaded.
    #[error(transparent)]
    Ship(#[from] ShipError),
    /// The command could not be started.
    #[error(transparent)]
    Start(#[from] Box<LaunchError>),
    /// The name is not one of the graph's external components.
    #[error("`{0}` is not an external component of the run's graph")]
    NotExternal(String),
    /// The private folder or a file in it.
    #[error("{what}: {reason}")]
    Io {
        /// What was being made.
        what: String,
        /// Why it failed.
        reason: String,
    },
}

fn io(what: &str) -> impl Fn(std::io::Error) -> ExternalNodeError + '_ {
    move |e| ExternalNodeError::Io {
        what: what.to_owned(),
        reason: e.to_string(),
    }
}

/// Runs external component `name` of the run `shipped` (read from standard input) until its
/// command exits or standard input ends.
pub fn run_shipped(
    shipped: &ShippedRun,
    name: &str,
    run: &str,
    endpoint: &str,
) -> Result<Ended, ExternalNodeError> {
    let not_external = || ExternalNodeError::NotExternal(name.to_owned());
    let dir = tempfile::Builder::new()
        .prefix("lida-external-")
        .tempdir()
        .map_err(io("a private folder for the component's files"))?;
    let graph = shipped.graph.as_ref().ok_or_else(not_external)?;
    let graph = graph.load(dir.path())?;
    let own = shipped.external.clone().unwrap_or_default();
    own.write(dir.path())?;
    let zenoh_config = match &shipped.zenoh_config {
        Some(text) => Some(private_file(&dir.path().join("zenoh.json5"), text)?),
        None => None,
    };
    let mut child = start(&graph, &shipped.agent, name, run, endpoint, &|command| {
        command.envs(&own.env);
        zenoh_config.iter().for_each(|file| {
            command.env(crate::launcher::ZENOH_CONFIG_VAR, file);
        });
    })?;
    let closed = watch_stdin();
    let ended = loop {
        if let Ok(Some(status)) = child.try_wait() {
            stop_group(&mut child, Duration::ZERO);
            break Ended::Exited(status);
        }
        if !matches!(closed.try_recv(), Err(mpsc::TryRecvError::Empty)) {
            // Stopped and cleaned up before saying so: the session's standard error may be
            // gone too.
            stop_group(&mut child, GRACE);
            break Ended::SessionClosed;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    drop(dir);
    if matches!(ended, Ended::SessionClosed) {
        tracing::error!("standard input ended (the ssh session closed): `{name}` stopped");
    }
    Ok(ended)
}

/// Runs external component `name` of `graph` from its own folder (by hand, on a host with the
/// same files at the same paths) until its command exits.
pub fn run_in_place(
    graph: &Graph,
    agent: &AgentConfig,
    name: &str,
    run: &str,
    endpoint: &str,
    zenoh_config: Option<&Path>,
) -> Result<ExitStatus, ExternalNodeError> {
    let zenoh_config = zenoh_config.map(|p| std::path::absolute(p).unwrap_or(p.to_path_buf()));
    let mut child = start(graph, agent, name, run, endpoint, &|command| {
        zenoh_config.iter().for_each(|file| {
            command.env(crate::launcher::ZENOH_CONFIG_VAR, file);
        });
    })?;
    child.wait().map_err(io("waiting for the component"))
}

/// Whether `name` is an external component of `graph`.
pub fn is_external(graph: &Graph, name: &str) -> bool {
    graph.externals().any(|(i, _)| i.name == name)
}

/// Starts `name`'s command, in a process group of its own, `edit` adding to its environment.
fn start(
    graph: &Graph,
    agent: &AgentConfig,
    name: &str,
    run: &str,
    endpoint: &str,
    edit: &dyn Fn(&mut std::process::Command),
) -> Result<Child, ExternalNodeError> {
    let (instance, external) = graph
        .externals()
        .find(|(i, _)| i.name == name)
        .ok_or_else(|| ExternalNodeError::NotExternal(name.to_owned()))?;
    let agent = serde_json::to_string(agent).map_err(|e| ExternalNodeError::Io {
        what: "the agent config as JSON".into(),
        reason: e.to_string(),
    })?;
    let env = RunEnv {
        agent: &agent,
        run,
        endpoint,
        zenoh_config: None,
    };
    let child = spawn_external(&env, instance, external, |command| {
        edit(command);
        std::os::unix::process::CommandExt::process_group(command, 0);
    })
    .map_err(Box::new)?;
    Ok(child)
}

/// `text` in a new file at `path` that only its owner may read.
fn private_file(path: &Path, text: &str) -> Result<PathBuf, ExternalNodeError> {
    use std::io::Write;
    use std::os::unix::fs::OpenOptionsExt;
    let what = "the Zenoh config file";
    let mut file = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(0o600)
        .open(path)
        .map_err(io(what))?;
    file.write_all(text.as_bytes()).map_err(io(what))?;
    Ok(path.to_path_buf())
}

/// A channel that says (by a message, or by closing) when standard input ends.
fn watch_stdin() -> mpsc::Receiver<()> {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        use std::io::Read;
        let mut sink = [0u8; 256];
        while std::io::stdin().read(&mut sink).is_ok_and(|n| n > 0) {}
        let _ = tx.send(());
    });
    rx
}

/// Stops `child`'s process group: SIGTERM, up to `grace` for the leader to exit, then SIGKILL
/// to whatever is left of the group.
fn stop_group(child: &mut Child, grace: Duration) {
    let Ok(group) = i32::try_from(child.id()) else {
        return;
    };
    if !grace.is_zero() {
        // SAFETY: kill(2) with a negative pid signals that process group; no memory is shared.
        unsafe { libc::kill(-group, libc::SIGTERM) };
        let deadline = Instant::now() + grace;
        while Instant::now() < deadline && matches!(child.try_wait(), Ok(None)) {
            std::thread::sleep(Duration::from_millis(20));
        }
    }
    // SAFETY: as above; a group already gone gives ESRCH, which is fine.
    unsafe { libc::kill(-group, libc::SIGKILL) };
    let _ = child.wait();
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_zenoh_config_file_is_its_owners_alone() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let path = private_file(&dir.path().join("z.json5"), "{secret: 1}").unwrap();
        let mode = std::fs::metadata(&path).unwrap().permissions().mode();
        assert_eq!(mode & 0o777, 0o600);
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "{secret: 1}");
        assert!(private_file(&path, "again").is_err(), "never over a file");
    }
}
