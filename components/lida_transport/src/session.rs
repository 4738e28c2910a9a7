//! Opening Zenoh sessions the way every lida process does: multicast scouting off (runs on one
//! network never discover each other by accident), scouting delay 0 (a further session in one
//! process otherwise stalls ~500 ms), explicit listen and connect endpoints. A config file
//! (`--zenoh-config`) may add credentials and TLS (docs/distributed.md); one holding a password
//! that others may read is warned about.

use std::path::{Path, PathBuf};
use std::time::Duration;
use zenoh::{Config, Session, Wait};

/// The role of a session.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// A router (the launcher embeds one): routes between peers and clients.
    Router,
    /// A peer: connects to the endpoints given and, through the router's gossip, directly to
    /// the other peers.
    Peer,
    /// A client: all traffic through the router it connects to.
    Client,
}

impl Mode {
    fn as_str(self) -> &'static str {
        match self {
            Mode::Router => "router",
            Mode::Peer => "peer",
            Mode::Client => "client",
        }
    }
}

/// How to open a session.
#[derive(Clone, Debug)]
pub struct SessionOptions {
    /// Role.
    pub mode: Mode,
    /// Endpoints to listen on (e.g. `tcp/127.0.0.1:7447`).
    pub listen: Vec<String>,
    /// Endpoints to connect to.
    pub connect: Vec<String>,
    /// A Zenoh JSON5 config file to start from (our settings are applied over it).
    pub config_file: Option<PathBuf>,
    /// A Zenoh JSON5 config's text, used instead of `config_file`: a node started over ssh is
    /// given its config (credentials included) on its standard input, never as a file or an
    /// argument there.
    pub config_text: Option<String>,
    /// The link lease this session announces: the others drop it after this long without a
    /// word from it (`None`: the file's or Zenoh's default, 10 s). A partition shorter than the
    /// leases on both sides of a link loses nothing: TCP delivers what waited.
    pub lease: Option<Duration>,
}

impl SessionOptions {
    /// A peer connecting to `connect`, listening on an ephemeral loopback port so that the
    /// other peers it learns of through gossip can link to it directly.
    pub fn peer(connect: Vec<String>) -> Self {
        Self {
            mode: Mode::Peer,
            listen: vec!["tcp/127.0.0.1:0".into()],
            connect,
            config_file: None,
            config_text: None,
            lease: None,
        }
    }

    /// A client of the router at `connect`.
    pub fn client(connect: Vec<String>) -> Self {
        Self {
            mode: Mode::Client,
            listen: Vec::new(),
            connect,
            config_file: None,
            config_text: None,
            lease: None,
        }
    }
}

/// A session could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum TransportError {
    /// The config could not be built.
    #[error("zenoh config {what}: {reason}")]
    Config {
        /// What was being set.
        what: String,
        /// Why it failed.
        reason: String,
    },
    /// Zenoh refused to open the session (e.g. the listen port is taken).
    #[error(
        "cannot open a zenoh {mode} session (listen {listen:?}, connect {connect:?}): {reason}"
    )]
    Open {
        /// The role.
        mode: &'static str,
        /// Listen endpoints.
        listen: Vec<String>,
        /// Connect endpoints.
        connect: Vec<String>,
        /// Zenoh's words.
        reason: String,
    },
    /// A declaration (publisher, subscriber, token, queryable) failed.
    #[error("zenoh: cannot declare {what} on `{key}`: {reason}")]
    Declare {
        /// Publisher, subscriber, ...
        what: &'static str,
        /// The key expression.
        key: String,
        /// Zenoh's words.
        reason: String,
    },
}

impl TransportError {
    /// A failed declaration.
    pub fn declare(what: &'static str, key: &str, reason: impl std::fmt::Display) -> Self {
        Self::Declare {
            what,
            key: key.to_owned(),
            reason: reason.to_string(),
        }
    }
}

fn set(config: &mut Config, key: &str, json5: &str) -> Result<(), TransportError> {
    config
        .insert_json5(key, json5)
        .map_err(|e| TransportError::Config {
            what: format!("{key} = {json5}"),
            reason: e.to_string(),
        })
}

/// Warns when the Zenoh config at `path` holds a password and others than its owner may read
/// it (passwords belong in files only their user can read, never on a command line).
fn warn_if_readable(path: &Path) {
    use std::os::unix::fs::PermissionsExt;
    let Ok(meta) = std::fs::metadata(path) else {
        return;
    };
    let holds_password = std::fs::read_to_string(path).is_ok_and(|text| text.contains("password"));
    if holds_password && meta.permissions().mode() & 0o077 != 0 {
        tracing::warn!(
            "{} holds a password and others may read it: chmod 600 it",
            path.display()
        );
    }
}

/// Builds the Zenoh config of `options`.
pub fn config(options: &SessionOptions) -> Result<Config, TransportError> {
    let mut config = match &options.config_file {
        _ if options.config_text.is_some() => {
            let text = options.config_text.as_deref().unwrap_or_default();
            Config::from_json5(text).map_err(|e| TransportError::Config {
                what: "the config given on standard input".into(),
                reason: e.to_string(),
            })?
        }
        Some(path) => {
            warn_if_readable(path);
            Config::from_file(path).map_err(|e| TransportError::Config {
                what: format!("file {}", path.display()),
                reason: e.to_string(),
            })?
        }
        None => Config::default(),
    };
    if let Some(lease) = options.lease {
        let ms = lease.as_millis().max(1).to_string();
        set(&mut config, "transport/link/tx/lease", &ms)?;
    }
    set(
        &mut config,
        "mode",
        &format!("\"{}\"", options.mode.as_str()),
    )?;
    set(&mut config, "scouting/multicast/enabled", "false")?;
    set(&mut config, "scouting/delay", "0")?;
    let list = |v: &[String]| serde_json::to_string(v).unwrap_or_else(|_| "[]".into());
    set(&mut config, "listen/endpoints", &list(&options.listen))?;
    set(&mut config, "connect/endpoints", &list(&options.connect))?;
    Ok(config)
}

/// Opens a session.
pub fn open(options: &SessionOptions) -> Result<Session, TransportError> {
    zenoh::open(config(options)?)
        .wait()
        .map_err(|e| TransportError::Open {
            mode: options.mode.as_str(),
            listen: options.listen.clone(),
            connect: options.connect.clone(),
            reason: e.to_string(),
        })
}

/// A loopback TCP endpoint on a port that was free a moment ago (the OS picked it). Zenoh's
/// own port-0 listening does not report the port it got through the stable API.
pub fn free_loopback_endpoint() -> Result<String, TransportError> {
    concrete_endpoint("tcp/127.0.0.1:0")
}

/// `endpoint` with a port of 0 (`tcp/<host>:0`, "any free port") replaced by a port of that
/// host that was free a moment ago, so that others can be told where to connect; any other
/// endpoint as it is.
pub fn concrete_endpoint(endpoint: &str) -> Result<String, TransportError> {
    let Some(host) = endpoint
        .strip_prefix("tcp/")
        .and_then(|address| address.strip_suffix(":0"))
    else {
        return Ok(endpoint.to_owned());
    };
    let error = |e: std::io::Error| TransportError::Config {
        what: format!("a free port for {endpoint}"),
        reason: e.to_string(),
    };
    let listener = std::net::TcpListener::bind(format!("{host}:0")).map_err(error)?;
    let port = listener.local_addr().map_err(error)?.port();
    Ok(format!("tcp/{host}:{port}"))
}

#[cfg(test)]
mod tests {
    use super::concrete_endpoint;

    #[test]
    fn port_zero_becomes_a_port_that_can_be_listened_on_and_others_stay() {
        let endpoint = concrete_endpoint("tcp/127.0.0.1:0").unwrap();
        let port: u16 = endpoint
            .strip_prefix("tcp/127.0.0.1:")
            .and_then(|p| p.parse().ok())
            .unwrap();
        assert_ne!(port, 0);
        assert!(std::net::TcpListener::bind(("127.0.0.1", port)).is_ok());
        for kept in ["tcp/127.0.0.1:7447", "tcp/127.0.0.1:10", "udp/127.0.0.1:0"] {
            assert_eq!(concrete_endpoint(kept).unwrap(), kept);
        }
        assert!(concrete_endpoint("tcp/no.such.host.invalid:0").is_err());
    }
}
