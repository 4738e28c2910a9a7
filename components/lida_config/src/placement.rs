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
//! host = "agent-host"     # not "local": started over ssh (below), or printed to run by hand
//!
//! [hosts.agent-host]
//! ssh = "lida@10.0.0.2"   # the ssh destination: the user's keys, agent and ssh_config apply
//! lida = "/opt/lida/bin/lida"   # optional: the remote binary (default `lida` on its PATH)
//! workdir = "/tmp"        # optional: where the remote processes run (default: ssh's)
//! env = { PYTHONPATH = "/opt/lida/python" }   # optional: for the external components there
//! ```
//!
//! A process on a host with an `ssh` entry is started by the launcher over ssh; on a host
//! without one (or `host = "manual"`) the launcher prints its command for someone to run.
//! An external component of the graph may be placed too, alone in a `[[process]]` of its own
//! (unplaced, it runs on the launcher's host).
//! [`load_placement`] parses (unknown keys, bad enum values and wrong types are errors naming
//! the field, with "did you mean"); [`validate_placement`] checks the values and that every
//! built-in component of the graph it is given appears exactly once.

use crate::{ConfigError, Loaded};
use lida_core::InvalidConfig;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

/// The longest `spin_us` accepted: 10 ms (polling longer than that only burns CPU).
pub const MAX_SPIN_US: u64 = 10_000;

/// The host the launcher runs itself: processes placed there are started by it.
pub const LOCAL_HOST: &str = "local";

/// A host whose processes the launcher does not start: it prints their commands instead (as
/// it does for any host without an `ssh` entry).
pub const MANUAL_HOST: &str = "manual";

/// How the launcher reaches a host (`[hosts.NAME]`).
#[derive(Clone, Debug, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HostConfig {
    /// The ssh destination (`user@host`, a `Host` alias of the user's ssh_config, or
    /// `ssh://user@host:port`), passed to the system's `ssh`.
    pub ssh: String,
    /// The `lida` binary there (default: `lida`, found on the remote PATH).
    #[serde(default)]
    pub lida: Option<String>,
    /// The folder the remote processes run in (default: where ssh starts them, the home).
    #[serde(default)]
    pub workdir: Option<String>,
    /// Environment variables for the external components placed there, on top of the
    /// remote login's (e.g. `PYTHONPATH`, `PATH`). They travel on the remote process's
    /// standard input, not its command line; names starting `LIDA_` are the launcher's.
    #[serde(default)]
    pub env: BTreeMap<String, String>,
}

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
    /// How to reach the hosts the processes name (`[hosts.NAME]`); a host without an entry is
    /// started by hand.
    #[serde(default)]
    pub hosts: BTreeMap<String, HostConfig>,
}

impl PlacementConfig {
    /// How the launcher reaches `host`: `None` for the local host and hosts started by hand.
    pub fn ssh_host(&self, host: &str) -> Option<&HostConfig> {
        self.hosts.get(host)
    }
}

/// Loads and parses a placement file. Does not check the components: see
/// [`validate_placement`].
pub fn load_placement(path: impl AsRef<Path>) -> Result<Loaded<PlacementConfig>, ConfigError> {
    crate::load(path.as_ref(), false, &[])
}

/// Validates a loaded placement against the names of the graph's built-in `components` and
/// its `externals`.
pub fn validate_placement(
    placement: &Loaded<PlacementConfig>,
    components: &[&str],
    externals: &[&str],
) -> Result<(), ConfigError> {
    check_placement_with(&placement.config, components, externals).map_err(|e| placement.locate(&e))
}

/// [`check_placement_with`] for a graph without external components.
pub fn check_placement(
    placement: &PlacementConfig,
    components: &[&str],
) -> Result<(), InvalidConfig> {
    check_placement_with(placement, components, &[])
}

/// Every check of a placement: `spin_us` in range, every process with components on a named
/// host, every one of `components` placed exactly once, each of `externals` at most once and
/// alone in its process, and no other name.
pub fn check_placement_with(
    placement: &PlacementConfig,
    components: &[&str],
    externals: &[&str],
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
            let known = || components.iter().chain(externals).copied();
            if !known().any(|c| c == name) {
                let mut e = InvalidConfig::unknown(path, "component", name, known());
                e.message = format!(
                    "{} (one of {})",
                    e.message,
                    known().collect::<Vec<_>>().join(", ")
                );
                return Err(e);
            }
            if externals.contains(&name.as_str()) && process.components.len() > 1 {
                return Err(InvalidConfig::new(
                    path,
                    format!(
                        "`{name}` is an external component: it runs as a process of its own, \
                         alone in its [[process]]"
                    ),
                ));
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
    check_hosts(placement)
}

/// Every `[hosts.NAME]` entry names a host a process runs on (not `local` or `manual`), with
/// an ssh destination that cannot be taken for an option, and non-empty paths.
fn check_hosts(placement: &PlacementConfig) -> Result<(), InvalidConfig> {
    let used: Vec<&str> = placement
        .processes
        .iter()
        .map(|p| p.host.as_str())
        .filter(|h| *h != LOCAL_HOST && *h != MANUAL_HOST)
        .collect();
    for (name, host) in &placement.hosts {
        let path = |field: &str| format!("hosts.{name}.{field}");
        if name == LOCAL_HOST || name == MANUAL_HOST {
            return Err(InvalidConfig::new(
                format!("hosts.{name}"),
                format!(
                    "`{name}` is not a host to reach over ssh: processes there are not started remotely"
                ),
            ));
        }
        if !used.contains(&name.as_str()) {
            let mut e =
                InvalidConfig::unknown(format!("hosts.{name}"), "host", name, used.iter().copied());
            e.message = format!("{}: no process runs there", e.message);
            return Err(e);
        }
        let ssh = host.ssh.trim();
        if ssh.is_empty() || ssh.starts_with('-') || ssh.contains(char::is_whitespace) {
            return Err(InvalidConfig::new(
                path("ssh"),
                format!(
                    "`{}`: an ssh destination such as `user@host` (no spaces, not starting with `-`)",
                    host.ssh
                ),
            ));
        }
        for (field, value) in [("lida", &host.lida), ("workdir", &host.workdir)] {
            if value.as_ref().is_some_and(|v| v.trim().is_empty()) {
                return Err(InvalidConfig::new(path(field), "must not be empty"));
            }
        }
        check_env(&host.env, &path("env"))?;
    }
    Ok(())
}

/// Every name of a host's `env` is a variable name (`[A-Za-z_][A-Za-z0-9_]*`) that is not one
/// the launcher sets (`LIDA_...`).
fn check_env(env: &BTreeMap<String, String>, path: &str) -> Result<(), InvalidConfig> {
    for name in env.keys() {
        let mut chars = name.chars();
        let valid = chars
            .next()
            .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
            && chars.all(|c| c.is_ascii_alphanumeric() || c == '_');
        if !valid {
            return Err(InvalidConfig::new(
                format!("{path}.{name}"),
                "not a variable name (letters, digits and `_`, not starting with a digit)",
            ));
        }
        if name.starts_with("LIDA_") {
            return Err(InvalidConfig::new(
                format!("{path}.{name}"),
                "the launcher sets the `LIDA_` variables itself (docs/components.md)",
            ));
        }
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
    fn hosts_name_used_hosts_with_a_destination() {
        let with = |entry: &str| {
            let text = format!(
                "[[process]]\ncomponents = [\"environment\"]\n[[process]]\ncomponents = [\"pam\", \"sms\"]\nhost = \"h\"\n{entry}"
            );
            check_placement(&parse(&text).unwrap(), &NAMES)
        };
        assert_eq!(with("[hosts.h]\nssh = \"lida@10.0.0.2\"\n"), Ok(()));
        let p = parse(
            "process = []\n[hosts.h]\nssh = \"u@h\"\nlida = \"/opt/lida\"\nworkdir = \"/tmp\"\n",
        )
        .unwrap();
        let h = p.ssh_host("h").unwrap();
        assert_eq!(
            (h.lida.as_deref(), h.workdir.as_deref()),
            (Some("/opt/lida"), Some("/tmp"))
        );
        assert!(p.ssh_host("local").is_none());
        let e = with("[hosts.hh]\nssh = \"u@h\"\n").unwrap_err();
        assert_eq!(e.path, "hosts.hh");
        assert!(e.message.contains("no process runs there"), "{e}");
        assert_eq!(e.candidates, ["h"]);
        for bad in ["-oProxyCommand=x", "", "a b"] {
            let e = with(&format!("[hosts.h]\nssh = {bad:?}\n")).unwrap_err();
            assert_eq!(e.path, "hosts.h.ssh", "{bad}");
        }
        assert_eq!(
            with("[hosts.h]\nssh = \"u@h\"\nlida = \" \"\n")
                .unwrap_err()
                .path,
            "hosts.h.lida"
        );
        assert_eq!(
            with("[hosts.local]\nssh = \"u@h\"\n").unwrap_err().path,
            "hosts.local"
        );
        assert_eq!(
            with("[hosts.h]\nssh = \"u@h\"\nenv = { PYTHONPATH = \"/opt/py\" }\n"),
            Ok(())
        );
        for bad in ["LIDA_ENDPOINT", "\"2X\"", "\"A-B\""] {
            let e = with(&format!(
                "[hosts.h]\nssh = \"u@h\"\nenv = {{ {bad} = \"x\" }}\n"
            ))
            .unwrap_err();
            assert!(e.path.starts_with("hosts.h.env."), "{bad}: {e}");
        }
        let err = parse("process = []\n[hosts.h]\nssh = \"u@h\"\nuser = \"x\"\n").unwrap_err();
        assert!(err.to_string().contains("unknown field `user`"), "{err}");
    }

    #[test]
    fn an_external_may_be_placed_alone_in_its_process() {
        let externals = ["py"];
        let mut p = three();
        assert_eq!(check_placement_with(&p, &NAMES, &externals), Ok(()));
        p.processes.push(ProcessGroup {
            components: vec!["py".into()],
            host: "h".into(),
        });
        assert_eq!(check_placement_with(&p, &NAMES, &externals), Ok(()));
        let e = check_placement(&p, &NAMES).unwrap_err();
        assert!(e.message.starts_with("unknown component `py`"), "{e}");
        p.processes[2].components.push("sms".into());
        let e = check_placement_with(&p, &NAMES, &externals).unwrap_err();
        assert_eq!(e.path, "process[2].components[0]");
        assert!(e.message.contains("alone in its [[process]]"), "{e}");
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
