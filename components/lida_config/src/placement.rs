//! Placement files: which components share a process, which host runs it, and how streams
//! travel between processes. A placement file:
//!
//! ```toml
//! frames = "zenoh"        # optional: "shm" | "zenoh"
//! messages = "shm"        # optional: "shm" | "zenoh"
//! spin_us = 100           # optional: 0 ..= 10000
//! recorder_core = "own"   # optional: "own" | "shared"
//!
//! [[process]]
//! components = ["environment"]
//! [[process]]
//! components = ["sensory_memory", "pam", "csm", "attention", "global_workspace",
//!               "procedural_memory", "action_selection", "sms"]
//! host = "agent-host"     # not "local": the launcher prints the command to run there
//! ```
//!
//! [`load_placement`] parses (unknown keys, bad enum values and wrong types are errors naming
//! the field, with "did you mean"); [`validate_placement`] checks the values and that every
//! component of the graph it is given appears exactly once.

use crate::{ConfigError, Loaded};
use lida_core::InvalidConfig;
use serde::Deserialize;
use std::path::Path;

/// The longest `spin_us` accepted: 10 ms (polling longer than that only burns CPU).
pub const MAX_SPIN_US: u64 = 10_000;

/// The host the launcher runs itself: processes placed there are started by it.
pub const LOCAL_HOST: &str = "local";

/// How a stream travels between two processes of one host.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Transport {
    /// iceoryx2 shared memory.
    Shm,
    /// Zenoh (TCP on loopback between processes of one host).
    Zenoh,
}

/// Where a recorder started by the launcher runs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RecorderCore {
    /// On a CPU of its own, with the local nodes on the others (when the launcher may use two
    /// or more).
    #[default]
    Own,
    /// On every CPU, with the nodes.
    Shared,
}

/// One process of a placement (`[[process]]`).
#[derive(Clone, Debug, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProcessGroup {
    /// Components it runs, one thread each.
    pub components: Vec<String>,
    /// Host name; [`LOCAL_HOST`] (the default) means the launcher starts it.
    #[serde(default = "local")]
    pub host: String,
}

fn local() -> String {
    LOCAL_HOST.into()
}

/// A placement file.
#[derive(Clone, Debug, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlacementConfig {
    /// How frames reach Sensory Memory; default: `shm` when the environment and Sensory Memory
    /// run on the same host, `zenoh` otherwise.
    #[serde(default)]
    pub frames: Option<Transport>,
    /// How messages travel between processes of one host (default `shm`). They always go on
    /// Zenoh too, for observers and other hosts.
    #[serde(default)]
    pub messages: Option<Transport>,
    /// How long, in µs, a node polls its shared-memory inputs for the next message before it
    /// sleeps in the kernel, and after each wake-up (default 100: producers wake their
    /// consumers when they start computing a message, so the consumers poll while it is
    /// computed). 0 sleeps at once: the least CPU, about a third of the lockstep rate. At most
    /// [`MAX_SPIN_US`].
    #[serde(default)]
    pub spin_us: Option<u64>,
    /// Where a recorder started by the launcher runs (default `own`). The nodes' polling keeps
    /// every CPU they can reach busy, so a recorder sharing them slows the run several times
    /// its own CPU share.
    #[serde(default)]
    pub recorder_core: Option<RecorderCore>,
    /// The processes (`[[process]]`).
    #[serde(rename = "process")]
    pub processes: Vec<ProcessGroup>,
}

/// Loads and parses a placement file. Does not check the components: see
/// [`validate_placement`].
pub fn load_placement(path: impl AsRef<Path>) -> Result<Loaded<PlacementConfig>, ConfigError> {
    crate::load(path.as_ref(), false, &[])
}

/// Validates a loaded placement against the names of the graph's `components`.
pub fn validate_placement(
    placement: &Loaded<PlacementConfig>,
    components: &[&str],
) -> Result<(), ConfigError> {
    check_placement(&placement.config, components).map_err(|e| placement.locate(&e))
}

/// Every check of a placement: `spin_us` in range, every process with components on a named
/// host, every one of `components` placed exactly once and no other name.
pub fn check_placement(
    placement: &PlacementConfig,
    components: &[&str],
) -> Result<(), InvalidConfig> {
    if let Some(us) = placement.spin_us
        && us > MAX_SPIN_US
    {
        return Err(InvalidConfig::new(
            "spin_us",
            format!("{us}: at most {MAX_SPIN_US} (polling longer than that only burns CPU)"),
        ));
    }
    let mut placed: Vec<&str> = Vec::new();
    for (i, process) in placement.processes.iter().enumerate() {
        if process.components.is_empty() {
            return Err(InvalidConfig::new(
                format!("process[{i}].components"),
                "a process needs at least one component",
            ));
        }
        if process.host.trim().is_empty() {
            return Err(InvalidConfig::new(
                format!("process[{i}].host"),
                format!("must name a host (`{LOCAL_HOST}`: this one)"),
            ));
        }
        for (j, name) in process.components.iter().enumerate() {
            let path = format!("process[{i}].components[{j}]");
            if !components.contains(&name.as_str()) {
                let mut e =
                    InvalidConfig::unknown(path, "component", name, components.iter().copied());
                e.message = format!("{} (one of {})", e.message, components.join(", "));
                return Err(e);
            }
            if placed.contains(&name.as_str()) {
                return Err(InvalidConfig::new(
                    path,
                    format!("`{name}` is placed twice"),
                ));
            }
            placed.push(name);
        }
    }
    if let Some(missing) = components.iter().find(|c| !placed.contains(c)) {
        return Err(InvalidConfig::new(
            "process",
            format!("component `{missing}` is not placed"),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const NAMES: [&str; 3] = ["environment", "pam", "sms"];

    fn parse(text: &str) -> Result<PlacementConfig, toml::de::Error> {
        toml::from_str(text)
    }

    fn three() -> PlacementConfig {
        parse("[[process]]\ncomponents = [\"environment\"]\n[[process]]\ncomponents = [\"pam\", \"sms\"]\nhost = \"h\"\n")
            .unwrap()
    }

    #[test]
    fn enums_parse_from_their_names() {
        let p = parse(
            "frames = \"zenoh\"\nmessages = \"shm\"\nrecorder_core = \"shared\"\nprocess = []\n",
        )
        .unwrap();
        assert_eq!(p.frames, Some(Transport::Zenoh));
        assert_eq!(p.messages, Some(Transport::Shm));
        assert_eq!(p.recorder_core, Some(RecorderCore::Shared));
        let err = parse("frames = \"udp\"\nprocess = []\n").unwrap_err();
        assert!(err.to_string().contains("unknown variant `udp`"), "{err}");
        let p = three();
        assert_eq!(p.processes[0].host, LOCAL_HOST);
        assert_eq!((p.frames, p.recorder_core), (None, None));
    }

    #[test]
    fn every_component_once_and_known() {
        assert_eq!(check_placement(&three(), &NAMES), Ok(()));
        let mut p = three();
        p.processes[1].components.pop();
        let e = check_placement(&p, &NAMES).unwrap_err();
        assert_eq!(
            (e.path.as_str(), e.message.as_str()),
            ("process", "component `sms` is not placed")
        );
        let mut p = three();
        p.processes[0].components.push("pam".into());
        let e = check_placement(&p, &NAMES).unwrap_err();
        assert_eq!(e.path, "process[1].components[0]");
        assert!(e.message.contains("placed twice"), "{e}");
        let mut p = three();
        p.processes[1].components[0] = "pamm".into();
        let e = check_placement(&p, &NAMES).unwrap_err();
        assert_eq!(e.path, "process[1].components[0]");
        assert!(e.message.starts_with("unknown component `pamm`"), "{e}");
        assert_eq!(e.candidates, NAMES);
        let mut p = three();
        p.processes[1].components.clear();
        assert_eq!(
            check_placement(&p, &NAMES).unwrap_err().path,
            "process[1].components"
        );
        let mut p = three();
        p.processes[1].host = " ".into();
        assert_eq!(
            check_placement(&p, &NAMES).unwrap_err().path,
            "process[1].host"
        );
    }

    #[test]
    fn spin_us_has_an_upper_bound() {
        let mut p = three();
        p.spin_us = Some(MAX_SPIN_US);
        assert_eq!(check_placement(&p, &NAMES), Ok(()));
        p.spin_us = Some(MAX_SPIN_US + 1);
        let e = check_placement(&p, &NAMES).unwrap_err();
        assert_eq!(e.path, "spin_us");
        assert!(e.message.starts_with("10001: at most 10000"), "{e}");
    }
}
