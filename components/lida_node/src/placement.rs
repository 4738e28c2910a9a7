//! Placements: which components share a process and which host runs it. A placement file:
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
//! Every built-in component of the graph appears exactly once, by its instance name; external
//! components run as processes of their own on the launcher's host. Without a file, every
//! component is its own local process.

use lida_graph::{ComponentKind, Graph, PortRef};
use serde::Deserialize;
use std::path::Path;

/// The longest `spin_us` accepted: 10 ms.
pub const MAX_SPIN_US: u64 = 10_000;

/// One process of a placement.
#[derive(Clone, Debug, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProcessGroup {
    /// Components it runs, one thread each.
    pub components: Vec<String>,
    /// Host name; `local` (the default) means the launcher starts it.
    #[serde(default = "local")]
    pub host: String,
}

fn local() -> String {
    "local".into()
}

/// A placement file.
#[derive(Clone, Debug, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Placement {
    /// How frames reach Sensory Memory: `shm` or `zenoh`; default: `shm` when the environment
    /// and Sensory Memory run on the same host, `zenoh` otherwise.
    #[serde(default)]
    pub frames: Option<String>,
    /// How messages travel between processes of one host: `shm` (iceoryx2, the default) or
    /// `zenoh`. They always go on Zenoh too, for observers and other hosts.
    #[serde(default)]
    pub messages: Option<String>,
    /// How long, in µs, a node polls its shared-memory inputs for the next message before it
    /// sleeps in the kernel, and after each wake-up (default 100: producers wake their
    /// consumers when they start computing a message, so the consumers poll while it is
    /// computed). 0 sleeps at once: the least CPU, and a lower lockstep rate.
    #[serde(default)]
    pub spin_us: Option<u64>,
    /// Where a recorder started by the launcher runs: `own` (the default), on a CPU of its
    /// own with the local nodes on the others (when the launcher may use two or more), or
    /// `shared`, on every CPU with the nodes. The nodes' polling keeps every CPU they can reach
    /// busy, so a recorder sharing them slows the run several times its own CPU share.
    #[serde(default)]
    pub recorder_core: Option<String>,
    /// The processes (`[[process]]`).
    #[serde(rename = "process")]
    pub processes: Vec<ProcessGroup>,
}

/// A placement that cannot be used.
#[derive(Debug, thiserror::Error)]
#[error("placement {file}: {message}")]
pub struct PlacementError {
    /// The file (or `default`).
    pub file: String,
    /// What is wrong.
    pub message: String,
}

impl Placement {
    /// One local process per built-in component of `graph`.
    pub fn one_per_component(graph: &Graph) -> Self {
        Self {
            frames: None,
            messages: None,
            spin_us: None,
            recorder_core: None,
            processes: builtins(graph)
                .map(|name| ProcessGroup {
                    components: vec![name.to_owned()],
                    host: local(),
                })
                .collect(),
        }
    }

    /// Every built-in component of `graph` in one local process.
    pub fn single_process(graph: &Graph) -> Self {
        Self {
            frames: None,
            messages: None,
            spin_us: None,
            recorder_core: None,
            processes: vec![ProcessGroup {
                components: builtins(graph).map(str::to_owned).collect(),
                host: local(),
            }],
        }
    }

    /// Reads a placement file and checks it against `graph`.
    pub fn load(path: &Path, graph: &Graph) -> Result<Self, PlacementError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| PlacementError {
            file: file.clone(),
            message: format!("cannot read: {e}"),
        })?;
        let placement: Placement = toml::from_str(&text).map_err(|e| PlacementError {
            file: file.clone(),
            message: e.to_string(),
        })?;
        placement
            .check(graph)
            .map_err(|message| PlacementError { file, message })?;
        Ok(placement)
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

    /// How frames travel in this placement: over shared memory when the environment and a
    /// built-in Sensory Memory share a host.
    pub fn frames_mode(&self, graph: &Graph) -> crate::frames::FramesMode {
        use crate::frames::FramesMode;
        let environment = self.host_of_kind(graph, ComponentKind::Environment);
        match self.frames.as_deref().and_then(FramesMode::parse) {
            Some(mode) => mode,
            None if environment.is_some()
                && environment == self.host_of_kind(graph, ComponentKind::SensoryMemory) =>
            {
                FramesMode::Shm
            }
            None => FramesMode::Zenoh,
        }
    }

    /// The paths of process `index` (in `processes`): frames as [`Placement::frames_mode`]
    /// says; messages over shared memory with the components of the other processes on its
    /// host, unless `messages = "zenoh"`.
    pub fn wiring(&self, graph: &std::sync::Arc<Graph>, index: usize) -> crate::wiring::Wiring {
        let mut wiring = crate::wiring::Wiring::zenoh(graph.clone(), self.frames_mode(graph));
        if let Some(us) = self.spin_us {
            wiring.spin = std::time::Duration::from_micros(us);
        }
        if self.messages.as_deref() == Some("zenoh") {
            return wiring;
        }
        let host = &self.processes[index].host;
        wiring.shm_peers = self
            .processes
            .iter()
            .enumerate()
            .filter(|(i, p)| *i != index && p.host == *host)
            .flat_map(|(_, p)| p.components.iter().cloned())
            .collect();
        wiring
    }

    /// Whether a recorder started by the launcher gets a CPU of its own (`recorder_core`).
    pub fn recorder_has_own_core(&self) -> bool {
        self.recorder_core.as_deref() != Some("shared")
    }

    /// The ports published over shared memory by the processes on the launcher's host
    /// (`local`): a recorder there reads them from shared memory as well.
    pub fn local_shm_ports(&self, graph: &std::sync::Arc<Graph>) -> Vec<PortRef> {
        let mut ports = Vec::new();
        for (index, process) in self.processes.iter().enumerate() {
            if process.host != "local" {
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

    /// Every component exactly once, every name known.
    pub fn check(&self, graph: &Graph) -> Result<(), String> {
        for (field, value) in [("frames", &self.frames), ("messages", &self.messages)] {
            if let Some(v) = value
                && crate::frames::FramesMode::parse(v).is_none()
            {
                return Err(format!("{field} = `{v}`: one of `shm`, `zenoh`"));
            }
        }
        if let Some(v) = &self.recorder_core
            && v != "own"
            && v != "shared"
        {
            return Err(format!("recorder_core = `{v}`: one of `own`, `shared`"));
        }
        if let Some(us) = self.spin_us
            && us > MAX_SPIN_US
        {
            return Err(format!(
                "spin_us = {us}: at most {MAX_SPIN_US} (polling longer than that only burns CPU)"
            ));
        }
        let mut seen = Vec::new();
        for (i, p) in self.processes.iter().enumerate() {
            if p.components.is_empty() {
                return Err(format!("process[{i}] has no components"));
            }
            for (j, name) in p.components.iter().enumerate() {
                if !builtins(graph).any(|b| b == name) {
                    let names: Vec<&str> = builtins(graph).collect();
                    return Err(format!(
                        "process[{i}].components[{j}]: unknown component `{name}` (one of {}; external components run on their own)",
                        names.join(", ")
                    ));
                }
                if seen.contains(&name.as_str()) {
                    return Err(format!(
                        "process[{i}].components[{j}]: `{name}` is placed twice"
                    ));
                }
                seen.push(name.as_str());
            }
        }
        if let Some(missing) = builtins(graph).find(|c| !seen.contains(c)) {
            return Err(format!("component `{missing}` is not placed"));
        }
        Ok(())
    }
}

/// The names of `graph`'s built-in instances, which a placement puts in processes.
fn builtins(graph: &Graph) -> impl Iterator<Item = &str> {
    graph
        .instances
        .iter()
        .filter(|i| i.kind().is_some())
        .map(|i| i.name.as_str())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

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
        assert!(p.check(g).unwrap_err().contains("`sms` is not placed"));
        let mut p = Placement::one_per_component(g);
        p.processes[1].components.push("pam".into());
        assert!(p.check(g).unwrap_err().contains("placed twice"));
        p.processes[1].components[1] = "pamm".into();
        assert!(p.check(g).unwrap_err().contains("unknown component `pamm`"));
        let mut p = Placement::one_per_component(g);
        p.messages = Some("udp".into());
        assert!(p.check(g).unwrap_err().contains("messages = `udp`"));
        p.messages = None;
        p.spin_us = Some(MAX_SPIN_US + 1);
        assert!(p.check(g).unwrap_err().contains("spin_us = 10001"));
        p.spin_us = Some(200);
        assert!(p.check(g).is_ok());
        assert!(p.recorder_has_own_core());
        p.recorder_core = Some("mine".into());
        assert!(p.check(g).unwrap_err().contains("recorder_core = `mine`"));
        p.recorder_core = Some("shared".into());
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
        p.messages = Some("zenoh".into());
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
}
