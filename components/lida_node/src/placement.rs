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
//! Every component appears exactly once. Without a file, every component is its own local
//! process.

use crate::graph::ComponentKind;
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
    /// One local process per component.
    pub fn one_per_component() -> Self {
        Self {
            frames: None,
            messages: None,
            spin_us: None,
            recorder_core: None,
            processes: ComponentKind::ALL
                .iter()
                .map(|c| ProcessGroup {
                    components: vec![c.name().into()],
                    host: local(),
                })
                .collect(),
        }
    }

    /// Every component in one local process.
    pub fn single_process() -> Self {
        Self {
            frames: None,
            messages: None,
            spin_us: None,
            recorder_core: None,
            processes: vec![ProcessGroup {
                components: ComponentKind::ALL.iter().map(|c| c.name().into()).collect(),
                host: local(),
            }],
        }
    }

    /// Reads and checks a placement file.
    pub fn load(path: &Path) -> Result<Self, PlacementError> {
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
            .check()
            .map_err(|message| PlacementError { file, message })?;
        Ok(placement)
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
        match self.frames.as_deref().and_then(FramesMode::parse) {
            Some(mode) => mode,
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
        if self.messages.as_deref() == Some("zenoh") {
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
        self.recorder_core.as_deref() != Some("shared")
    }

    /// The ports published over shared memory by the processes on the launcher's host
    /// (`local`): a recorder there reads them from shared memory as well.
    pub fn local_shm_ports(&self) -> Vec<(ComponentKind, &'static str)> {
        let mut ports = Vec::new();
        for (index, process) in self.processes.iter().enumerate() {
            if process.host != "local" {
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

    /// Every component exactly once, every name known.
    pub fn check(&self) -> Result<(), String> {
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
                let kind = ComponentKind::from_name(name).ok_or_else(|| {
                    let names: Vec<&str> = ComponentKind::ALL.iter().map(|c| c.name()).collect();
                    format!(
                        "process[{i}].components[{j}]: unknown component `{name}` (one of {})",
                        names.join(", ")
                    )
                })?;
                if seen.contains(&kind) {
                    return Err(format!(
                        "process[{i}].components[{j}]: `{name}` is placed twice"
                    ));
                }
                seen.push(kind);
            }
        }
        if let Some(missing) = ComponentKind::ALL.iter().find(|c| !seen.contains(c)) {
            return Err(format!("component `{}` is not placed", missing.name()));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn placements_must_place_every_component_once() {
        assert!(Placement::one_per_component().check().is_ok());
        assert!(Placement::single_process().check().is_ok());
        let mut p = Placement::one_per_component();
        p.processes.pop();
        assert!(p.check().unwrap_err().contains("`sms` is not placed"));
        let mut p = Placement::one_per_component();
        p.processes[1].components.push("pam".into());
        assert!(p.check().unwrap_err().contains("placed twice"));
        p.processes[1].components[1] = "pamm".into();
        assert!(p.check().unwrap_err().contains("unknown component `pamm`"));
        let mut p = Placement::one_per_component();
        p.messages = Some("udp".into());
        assert!(p.check().unwrap_err().contains("messages = `udp`"));
        p.messages = None;
        p.spin_us = Some(MAX_SPIN_US + 1);
        assert!(p.check().unwrap_err().contains("spin_us = 10001"));
        p.spin_us = Some(200);
        assert!(p.check().is_ok());
        assert!(p.recorder_has_own_core());
        p.recorder_core = Some("mine".into());
        assert!(p.check().unwrap_err().contains("recorder_core = `mine`"));
        p.recorder_core = Some("shared".into());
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
        p.messages = Some("zenoh".into());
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
}
