//! Placements: which components share a process and which host runs it. The file format, its
//! parsing and its checks live in `lida_config` ([`PlacementConfig`], errors located by file,
//! line and field); this module knows the run's graph and derives the wiring from it.
//! A placement file:
//!
//! ```toml
//! [[process]]
//! components = ["environment"]
//! [[process]]
//! components = ["sensory_memory", "pam", "csm", "attention", "global_workspace",
//!               "procedural_memory", "action_selection", "sms"]
//! host = "agent-host"   # not "local": the launcher prints the command to run there
//! ```
//!
//! Every built-in component of the graph appears exactly once, by its instance name; an
//! external component may appear alone in a process of its own, to run on that process's host
//! (unplaced, it runs on the launcher's). Without a file, every built-in component is its own
//! local process.

use lida_config::ConfigError;
use lida_core::InvalidConfig;
use lida_graph::{ComponentKind, Graph, PortRef};
use std::ops::{Deref, DerefMut};
use std::path::Path;
use std::sync::Arc;

pub use lida_config::{
    HostConfig, LOCAL_HOST, MANUAL_HOST, MAX_SPIN_US, PlacementConfig, ProcessGroup, RecorderCore,
    Transport,
};

/// A placement: a [`PlacementConfig`] (its fields read through `Deref`, as
/// `placement.processes`) with what the graph derives from it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Placement(PlacementConfig);

impl Deref for Placement {
    type Target = PlacementConfig;

    fn deref(&self) -> &PlacementConfig {
        &self.0
    }
}

impl DerefMut for Placement {
    fn deref_mut(&mut self) -> &mut PlacementConfig {
        &mut self.0
    }
}

/// A placement that cannot be used on this machine (`--node-cpus` naming a CPU the process may
/// not run on). Problems in a placement file are [`ConfigError`]s.
#[derive(Debug, thiserror::Error)]
#[error("placement {file}: {message}")]
pub struct PlacementError {
    /// The file or option (`--node-cpus`).
    pub file: String,
    /// What is wrong.
    pub message: String,
}

/// The names of `graph`'s built-in instances, which a placement puts in processes, in the
/// graph's order.
fn builtins(graph: &Graph) -> Vec<&str> {
    graph
        .instances
        .iter()
        .filter(|i| i.kind().is_some())
        .map(|i| i.name.as_str())
        .collect()
}

/// The names of `graph`'s external instances, which a placement may put on a host.
fn externals(graph: &Graph) -> Vec<&str> {
    graph.externals().map(|(i, _)| i.name.as_str()).collect()
}

/// `processes` with the defaults for everything else.
fn with_processes(processes: Vec<ProcessGroup>) -> Placement {
    Placement(PlacementConfig {
        frames: None,
        messages: None,
        spin_us: None,
        recorder_core: None,
        processes,
        hosts: Default::default(),
    })
}

impl Placement {
    /// One local process per built-in component of `graph`.
    pub fn one_per_component(graph: &Graph) -> Self {
        with_processes(
            builtins(graph)
                .into_iter()
                .map(|c| ProcessGroup {
                    components: vec![c.into()],
                    host: LOCAL_HOST.into(),
                })
                .collect(),
        )
    }

    /// Every built-in component of `graph` in one local process.
    pub fn single_process(graph: &Graph) -> Self {
        with_processes(vec![ProcessGroup {
            components: builtins(graph).into_iter().map(String::from).collect(),
            host: LOCAL_HOST.into(),
        }])
    }

    /// Reads a placement file and checks it against `graph`; errors name the file, line and
    /// field.
    // Once, at start-up, like every config error (see lida_config): boxing buys nothing.
    #[allow(clippy::result_large_err)]
    pub fn load(path: &Path, graph: &Graph) -> Result<Self, ConfigError> {
        let loaded = lida_config::load_placement(path)?;
        lida_config::validate_placement(&loaded, &builtins(graph), &externals(graph))?;
        Ok(Self(loaded.config))
    }

    /// The typed config.
    pub fn config(&self) -> &PlacementConfig {
        &self.0
    }

    /// This placement after `edit`, e.g.
    /// `Placement::one_per_component(&graph).with(|p| p.spin_us = Some(0))` (unchecked: see
    /// [`Placement::check`]).
    pub fn with(mut self, edit: impl FnOnce(&mut PlacementConfig)) -> Self {
        edit(&mut self.0);
        self
    }

    /// Whether process `index` holds an external component of `graph` (then it holds it alone)
    /// rather than built-in ones.
    pub fn is_external(&self, graph: &Graph, index: usize) -> bool {
        self.processes[index]
            .components
            .iter()
            .any(|c| graph.instance(c).is_some_and(|i| i.kind().is_none()))
    }

    /// The host that runs the component called `name`.
    pub fn host_of(&self, name: &str) -> Option<&str> {
        self.processes
            .iter()
            .find(|p| p.components.iter().any(|c| c == name))
            .map(|p| p.host.as_str())
    }

    /// The host that runs `graph`'s instance of `kind`.
    pub fn host_of_kind(&self, graph: &Graph, kind: ComponentKind) -> Option<&str> {
        self.host_of(&graph.of_kind(kind)?.name)
    }

    /// How frames travel in this placement: as the file says, else over shared memory when the
    /// environment and a built-in Sensory Memory share a host.
    pub fn frames_mode(&self, graph: &Graph) -> crate::frames::FramesMode {
        use crate::frames::FramesMode;
        let environment = graph.environment().and_then(|e| self.host_of(&e.name));
        // The built-in readers of the environment's frames (Sensory Memory in the paper's).
        let frame = graph.environment().map(|e| lida_graph::PortRef {
            component: e.name.clone(),
            port: lida_graph::ports::ENVIRONMENT_FRAME.name.to_owned(),
        });
        let readers_here = frame.as_ref().is_some_and(|frame| {
            let mut readers = graph
                .consumers(frame)
                .filter(|(i, _)| i.kind().is_some())
                .peekable();
            readers.peek().is_some() && readers.all(|(i, _)| self.host_of(&i.name) == environment)
        });
        match self.frames {
            Some(Transport::Shm) => FramesMode::Shm,
            Some(Transport::Zenoh) => FramesMode::Zenoh,
            None if environment.is_some() && readers_here => FramesMode::Shm,
            None => FramesMode::Zenoh,
        }
    }

    /// The paths of process `index` (in `processes`): frames as [`Placement::frames_mode`]
    /// says; messages over shared memory with the components of the other processes on its
    /// host, unless `messages = "zenoh"`.
    pub fn wiring(&self, graph: &Arc<Graph>, index: usize) -> crate::wiring::Wiring {
        let mut wiring = crate::wiring::Wiring::zenoh(graph.clone(), self.frames_mode(graph));
        if let Some(us) = self.spin_us {
            wiring.spin = std::time::Duration::from_micros(us);
        }
        if self.messages == Some(Transport::Zenoh) {
            return wiring;
        }
        let host = &self.processes[index].host;
        wiring.shm_peers = self
            .processes
            .iter()
            .enumerate()
            .filter(|(i, p)| *i != index && p.host == *host)
            .flat_map(|(_, p)| p.components.iter().cloned())
            // Externals speak Zenoh only.
            .filter(|c| graph.instance(c).is_some_and(|i| i.kind().is_some()))
            .collect();
        wiring
    }

    /// Whether a recorder started by the launcher gets a CPU of its own (`recorder_core`).
    pub fn recorder_has_own_core(&self) -> bool {
        self.recorder_core.unwrap_or_default() == RecorderCore::Own
    }

    /// The ports published over shared memory by the processes on the launcher's host
    /// (`local`): a recorder there reads them from shared memory as well.
    pub fn local_shm_ports(&self, graph: &Arc<Graph>) -> Vec<PortRef> {
        let mut ports = Vec::new();
        for (index, process) in self.processes.iter().enumerate() {
            if process.host != LOCAL_HOST || self.is_external(graph, index) {
                continue;
            }
            let wiring = self.wiring(graph, index);
            for instance in process.components.iter().filter_map(|n| graph.instance(n)) {
                for output in &instance.outputs {
                    let port = PortRef {
                        component: instance.name.clone(),
                        port: output.port.clone(),
                    };
                    if !wiring.shm_consumers(&port).is_empty() {
                        ports.push(port);
                    }
                }
            }
        }
        ports
    }

    /// Every built-in component of `graph` exactly once, every name known, `spin_us` in range
    /// (what [`Placement::load`] checks, for placements built in code).
    pub fn check(&self, graph: &Graph) -> Result<(), InvalidConfig> {
        lida_config::check_placement_with(&self.0, &builtins(graph), &externals(graph))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::FramesMode;

    fn graph() -> Arc<Graph> {
        Arc::new(lida_config::default_graph().config)
    }

    #[test]
    fn placements_must_place_every_component_once() {
        let g = &graph();
        assert!(Placement::one_per_component(g).check(g).is_ok());
        assert!(Placement::single_process(g).check(g).is_ok());
        let mut p = Placement::one_per_component(g);
        p.processes.pop();
        let message = |p: &Placement| p.check(g).unwrap_err().to_string();
        assert!(message(&p).contains("`sms` is not placed"));
        let mut p = Placement::one_per_component(g);
        p.processes[1].components.push("pam".into());
        assert!(message(&p).contains("placed twice"));
        p.processes[1].components[1] = "pamm".into();
        assert!(message(&p).contains("unknown component `pamm`"));
        let mut p = Placement::one_per_component(g);
        p.spin_us = Some(MAX_SPIN_US + 1);
        assert!(message(&p).contains("spin_us: 10001"));
        p.spin_us = Some(200);
        assert!(p.check(g).is_ok());
        assert!(p.recorder_has_own_core());
        p.recorder_core = Some(RecorderCore::Own);
        assert!(p.recorder_has_own_core());
        p.recorder_core = Some(RecorderCore::Shared);
        assert!(p.check(g).is_ok() && !p.recorder_has_own_core());
        assert_eq!(p.wiring(g, 3).spin, std::time::Duration::from_micros(200));
    }

    #[test]
    fn processes_of_one_host_share_memory_unless_told_otherwise() {
        let g = &graph();
        let has = |peers: &[String], name: &str| peers.iter().any(|p| p == name);
        let mut p = Placement::one_per_component(g);
        let sms = p.wiring(g, 8);
        assert_eq!(sms.shm_peers.len(), 8);
        assert!(!has(&sms.shm_peers, "sms"));
        p.processes[0].host = "env-host".into();
        assert!(p.wiring(g, 0).shm_peers.is_empty(), "alone on its host");
        assert!(!has(&p.wiring(g, 8).shm_peers, "environment"));
        p.messages = Some(Transport::Zenoh);
        assert!(p.wiring(g, 8).shm_peers.is_empty());
        let one = Placement::single_process(g);
        assert!(
            one.wiring(g, 0).shm_peers.is_empty(),
            "one process: Zenoh in-session"
        );
        assert!(one.local_shm_ports(g).is_empty());
        // Every agent module's output, not the environment's frame (frames have their path).
        let ports = Placement::one_per_component(g).local_shm_ports(g);
        assert_eq!(ports.len(), 8);
        assert!(ports.iter().any(|p| p.to_string() == "sms/output"));
        assert!(!ports.iter().any(|p| p.component == "environment"));
    }

    #[test]
    fn frames_follow_the_file_else_the_hosts() {
        let g = &graph();
        let mut p = Placement::one_per_component(g);
        assert_eq!(p.frames_mode(g), FramesMode::Shm, "one host");
        p.processes[0].host = "env-host".into();
        assert_eq!(p.frames_mode(g), FramesMode::Zenoh, "two hosts");
        p.frames = Some(Transport::Shm);
        assert_eq!(p.frames_mode(g), FramesMode::Shm);
        p.frames = Some(Transport::Zenoh);
        p.processes[0].host = LOCAL_HOST.into();
        assert_eq!(p.frames_mode(g), FramesMode::Zenoh);
    }
}
