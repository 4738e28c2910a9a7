//! Placements: which components share a process and which host runs it. The file format, its
//! parsing and its checks live in `lida_config` ([`PlacementConfig`], errors located by file,
//! line and field); this module knows the graph's components and derives the wiring from it.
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
//! Every component appears exactly once. Without a file, every component is its own local
//! process.

use crate::graph::ComponentKind;
use lida_config::ConfigError;
use lida_core::InvalidConfig;
use std::ops::{Deref, DerefMut};
use std::path::Path;

pub use lida_config::{
    LOCAL_HOST, MAX_SPIN_US, PlacementConfig, ProcessGroup, RecorderCore, Transport,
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

/// The names of every component of the graph, in its order.
fn component_names() -> Vec<&'static str> {
    ComponentKind::ALL.iter().map(|c| c.name()).collect()
}

/// `processes` with the defaults for everything else.
fn with_processes(processes: Vec<ProcessGroup>) -> Placement {
    Placement(PlacementConfig {
        frames: None,
        messages: None,
        spin_us: None,
        recorder_core: None,
        processes,
    })
}

impl Placement {
    /// One local process per component.
    pub fn one_per_component() -> Self {
        with_processes(
            component_names()
                .into_iter()
                .map(|c| ProcessGroup {
                    components: vec![c.into()],
                    host: LOCAL_HOST.into(),
                })
                .collect(),
        )
    }

    /// Every component in one local process.
    pub fn single_process() -> Self {
        with_processes(vec![ProcessGroup {
            components: component_names().into_iter().map(String::from).collect(),
            host: LOCAL_HOST.into(),
        }])
    }

    /// Reads and checks a placement file; errors name the file, line and field.
    // Once, at start-up, like every config error (see lida_config): boxing buys nothing.
    #[allow(clippy::result_large_err)]
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let loaded = lida_config::load_placement(path)?;
        lida_config::validate_placement(&loaded, &component_names())?;
        Ok(Self(loaded.config))
    }

    /// The typed config.
    pub fn config(&self) -> &PlacementConfig {
        &self.0
    }

    /// This placement after `edit`, e.g.
    /// `Placement::one_per_component().with(|p| p.spin_us = Some(0))` (unchecked: see
    /// [`Placement::check`]).
    pub fn with(mut self, edit: impl FnOnce(&mut PlacementConfig)) -> Self {
        edit(&mut self.0);
        self
    }

    /// The host that runs `kind`.
    pub fn host_of(&self, kind: ComponentKind) -> Option<&str> {
        self.processes
            .iter()
            .find(|p| p.components.iter().any(|c| c == kind.name()))
            .map(|p| p.host.as_str())
    }

    /// How frames travel in this placement.
    pub fn frames_mode(&self) -> crate::frames::FramesMode {
        use crate::frames::FramesMode;
        match self.frames {
            Some(Transport::Shm) => FramesMode::Shm,
            Some(Transport::Zenoh) => FramesMode::Zenoh,
            None if self.host_of(ComponentKind::Environment)
                == self.host_of(ComponentKind::SensoryMemory) =>
            {
                FramesMode::Shm
            }
            None => FramesMode::Zenoh,
        }
    }

    /// The paths of process `index` (in `processes`): frames as [`Placement::frames_mode`]
    /// says; messages over shared memory with the components of the other processes on its
    /// host, unless `messages = "zenoh"`.
    pub fn wiring(&self, index: usize) -> crate::wiring::Wiring {
        let mut wiring = crate::wiring::Wiring::zenoh(self.frames_mode());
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
            .flat_map(|(_, p)| p.components.iter())
            .filter_map(|name| ComponentKind::from_name(name))
            .collect();
        wiring
    }

    /// Whether a recorder started by the launcher gets a CPU of its own (`recorder_core`).
    pub fn recorder_has_own_core(&self) -> bool {
        self.recorder_core.unwrap_or_default() == RecorderCore::Own
    }

    /// The ports published over shared memory by the processes on the launcher's host
    /// (`local`): a recorder there reads them from shared memory as well.
    pub fn local_shm_ports(&self) -> Vec<(ComponentKind, &'static str)> {
        let mut ports = Vec::new();
        for (index, process) in self.processes.iter().enumerate() {
            if process.host != LOCAL_HOST {
                continue;
            }
            let wiring = self.wiring(index);
            for kind in process
                .components
                .iter()
                .filter_map(|n| ComponentKind::from_name(n))
            {
                for &port in kind.outputs() {
                    if !wiring.shm_consumers(kind, port).is_empty() {
                        ports.push((kind, port));
                    }
                }
            }
        }
        ports
    }

    /// Every component exactly once, every name known, `spin_us` in range (what
    /// [`Placement::load`] checks, for placements built in code).
    pub fn check(&self) -> Result<(), InvalidConfig> {
        lida_config::check_placement(&self.0, &component_names())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::FramesMode;

    #[test]
    fn placements_must_place_every_component_once() {
        assert!(Placement::one_per_component().check().is_ok());
        assert!(Placement::single_process().check().is_ok());
        let mut p = Placement::one_per_component();
        p.processes.pop();
        let message = |p: &Placement| p.check().unwrap_err().to_string();
        assert!(message(&p).contains("`sms` is not placed"));
        let mut p = Placement::one_per_component();
        p.processes[1].components.push("pam".into());
        assert!(message(&p).contains("placed twice"));
        p.processes[1].components[1] = "pamm".into();
        assert!(message(&p).contains("unknown component `pamm`"));
        let mut p = Placement::one_per_component();
        p.spin_us = Some(MAX_SPIN_US + 1);
        assert!(message(&p).contains("spin_us: 10001"));
        p.spin_us = Some(200);
        assert!(p.check().is_ok());
        assert!(p.recorder_has_own_core());
        p.recorder_core = Some(RecorderCore::Own);
        assert!(p.recorder_has_own_core());
        p.recorder_core = Some(RecorderCore::Shared);
        assert!(p.check().is_ok() && !p.recorder_has_own_core());
        assert_eq!(p.wiring(3).spin, std::time::Duration::from_micros(200));
    }

    #[test]
    fn processes_of_one_host_share_memory_unless_told_otherwise() {
        let mut p = Placement::one_per_component();
        let sms = p.wiring(8);
        assert_eq!(sms.shm_peers.len(), 8);
        assert!(!sms.shm_peers.contains(&ComponentKind::Sms));
        p.processes[0].host = "env-host".into();
        assert!(p.wiring(0).shm_peers.is_empty(), "alone on its host");
        assert!(!p.wiring(8).shm_peers.contains(&ComponentKind::Environment));
        p.messages = Some(Transport::Zenoh);
        assert!(p.wiring(8).shm_peers.is_empty());
        let one = Placement::single_process();
        assert!(
            one.wiring(0).shm_peers.is_empty(),
            "one process: Zenoh in-session"
        );
        assert!(one.local_shm_ports().is_empty());
        // Every agent module's output, not the environment's frame (frames have their path).
        let ports = Placement::one_per_component().local_shm_ports();
        assert_eq!(ports.len(), 8);
        assert!(ports.contains(&(ComponentKind::Sms, "output")));
        assert!(!ports.iter().any(|(k, _)| *k == ComponentKind::Environment));
    }

    #[test]
    fn frames_follow_the_file_else_the_hosts() {
        let mut p = Placement::one_per_component();
        assert_eq!(p.frames_mode(), FramesMode::Shm, "one host");
        p.processes[0].host = "env-host".into();
        assert_eq!(p.frames_mode(), FramesMode::Zenoh, "two hosts");
        p.frames = Some(Transport::Shm);
        assert_eq!(p.frames_mode(), FramesMode::Shm);
        p.frames = Some(Transport::Zenoh);
        p.processes[0].host = LOCAL_HOST.into();
        assert_eq!(p.frames_mode(), FramesMode::Zenoh);
    }
}
