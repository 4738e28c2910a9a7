//! What a launch is given and what it says back: [`LaunchOptions`], the [`LaunchObserver`]
//! that follows the run, the [`LaunchError`]s that stop it, and the defaults of the endpoint and
//! the peer timeout.

use crate::environment::TrialEnd;
use crate::placement::Placement;
use lida_core::{SmsCycle, Stamped};
use lida_graph::Graph;
use lida_runtime::Protocol;
use lida_transport::TransportError;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use super::RestartOptions;

/// Where `lida launch` listens unless told otherwise, and where clients look first.
pub const DEFAULT_ENDPOINT: &str = "tcp/127.0.0.1:7447";

/// The name of the launcher's own liveliness token: nodes exit when it goes away.
pub const LAUNCHER: &str = "launcher";

/// The name of the liveliness token of the recorder a launcher starts (`lida record
/// --announce`): the run waits for it.
pub const RECORDER: &str = "recorder";

/// The name of the liveliness token of the viewer a launcher starts (`lida view --announce`).
pub const VIEWER: &str = "viewer";

/// What to launch.
#[derive(Clone, Debug)]
pub struct LaunchOptions {
    /// Agent config file (passed to the children).
    pub agent: PathBuf,
    /// World config file.
    pub world: PathBuf,
    /// The graph to run.
    pub graph: Arc<Graph>,
    /// The file it came from, passed to the children (`None`: the built-in default graph).
    pub graph_file: Option<PathBuf>,
    /// Which components share a process.
    pub placement: Placement,
    /// The run (its `run_id` namespaces everything).
    pub protocol: Protocol,
    /// Where the embedded router listens (`None`: the default endpoint, or a free port if it is
    /// taken).
    pub listen: Option<String>,
    /// Join this existing router (e.g. `zenohd`) instead of embedding one; the nodes connect
    /// to it too.
    pub connect: Option<String>,
    /// The `lida` executable to start the nodes with.
    pub exe: PathBuf,
    /// Record the run to this MCAP file (a `lida record` child, up before the run starts).
    pub record: Option<PathBuf>,
    /// Serve the run live to Foxglove: a `lida view` child with these further arguments (its
    /// port, the configs), up before the run starts, as the recorder is.
    pub view: Option<Vec<String>>,
    /// How long components may take to come up.
    pub ready_timeout: Duration,
    /// Lockstep: how long the run may make no cycle progress before it stops, naming what it
    /// waits for (`Duration::ZERO`: never).
    pub stall_timeout: Duration,
    /// Pin every local node to these CPUs, whatever [`CpuPlan`] says (`None`: as it says). The
    /// bench measures a recorded run's nodes without their recorder this way.
    pub node_cpus: Option<Vec<usize>>,
    /// Run the placement's (single, local) process in this process, on threads, instead of
    /// as a `lida node` child: `lida run` of a graph with external components.
    pub in_process: bool,
    /// A Zenoh JSON5 config for the launcher's session and its children's (credentials, TLS:
    /// docs/distributed.md); with one, every session is a client of the router.
    pub zenoh_config: Option<PathBuf>,
    /// How long a remote host may stay unreachable before the run stops naming its
    /// components: every session's link lease (a shorter partition pauses the run and loses
    /// nothing).
    pub peer_timeout: Duration,
    /// Checkpoints, restarts and resuming (`--restart`, `--state-dir`, `--resume`).
    pub restart: RestartOptions,
    /// Per-component metrics: measured or not, served or not (`--metrics ADDR`).
    pub metrics: super::metrics::MetricsOptions,
}

/// How long a lockstep run may make no progress, unless `--stall-timeout` says otherwise.
pub const DEFAULT_STALL_TIMEOUT: Duration = Duration::from_secs(10);

/// How long hosts may stay apart before a run stops, unless `--peer-timeout` says otherwise.
pub const DEFAULT_PEER_TIMEOUT: Duration = Duration::from_secs(30);

/// Follows a launched run.
pub trait LaunchObserver {
    /// Every component is up; the run starts now.
    fn on_ready(&mut self, _endpoint: &str, _startup: Duration) {}
    /// The SMS finished a cycle.
    fn on_sms(&mut self, _cycle: &Stamped<SmsCycle>) {}
    /// A trial ended.
    fn on_trial(&mut self, _end: &TrialEnd) {}
    /// An instance made a live parameter change (`lida param set`).
    fn on_param_change(&mut self, _change: &lida_runtime::ParamChange) {}
    /// Flushes what it wrote of the run and says the trace's length (for a checkpoint).
    fn trace_len(&mut self) -> Option<u64> {
        None
    }
    /// The run rewinds to the start of `trial`, where the trace was `trace_len` long: what it
    /// wrote since goes.
    fn rewind(&mut self, _trial: u32, _trace_len: Option<u64>) {}
}

impl LaunchObserver for () {}

/// Why a launch failed.
#[derive(Debug, thiserror::Error)]
pub enum LaunchError {
    /// The bus failed.
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// A child could not be started.
    #[error("cannot start {what}: `{command}` in {dir}: {reason}")]
    Spawn {
        /// What it is (`component `attention``, `the recorder`, `node process sms,pam`).
        what: String,
        /// The command line, as run.
        command: String,
        /// The working directory it was run in.
        dir: String,
        /// Why.
        reason: String,
    },
    /// Components did not come up in time.
    #[error("components not up after {seconds} s (--ready-timeout): {missing}")]
    NotReady {
        /// Seconds waited.
        seconds: f64,
        /// Which.
        missing: String,
    },
    /// The recorder exited before the run started.
    #[error("the recorder exited before the run started ({status}): nothing was run")]
    RecorderFailed {
        /// Its exit status.
        status: String,
    },
    /// A component died during the run.
    #[error("component `{component}` died during the run ({status})")]
    ComponentDied {
        /// Which.
        component: String,
        /// Its exit status, if known.
        status: String,
    },
    /// A component failed and said why (a lockstep input it cannot decode, say).
    #[error("component `{component}` failed: {error}")]
    ComponentFailed {
        /// Which.
        component: String,
        /// Its error.
        error: String,
    },
    /// A lockstep run made no cycle progress for the stall timeout.
    #[error("the run made no progress for {seconds} s (--stall-timeout): {missing}")]
    Stalled {
        /// The stall timeout.
        seconds: f64,
        /// What the components await, by source port and stamp.
        missing: String,
    },
    /// Components on other hosts became unreachable for longer than the peer timeout (or
    /// died there).
    #[error(
        "unreachable for more than the peer timeout ({seconds} s), or dead: {components} on {hosts} (their host's link to the router is down, or they exited)"
    )]
    Unreachable {
        /// Which, comma-separated.
        components: String,
        /// Their hosts, comma-separated.
        hosts: String,
        /// The peer timeout.
        seconds: f64,
    },
    /// A child exited with an error after the run.
    #[error("process `{components}` exited with {status}")]
    ChildFailed {
        /// Its components.
        components: String,
        /// Its status.
        status: String,
    },
    /// A component died more often than it may be restarted.
    #[error(
        "component `{component}` died again after {restarts} restart(s) (--max-restarts): the run stops"
    )]
    TooManyRestarts {
        /// Which.
        component: String,
        /// Restarts it had.
        restarts: u32,
    },
    /// Checkpoints could not be kept, or a restart is not possible for this launch.
    #[error("checkpoints: {0}")]
    Checkpoint(String),
    /// A host of the placement could not be used over ssh.
    #[error("host `{host}`: {reason}")]
    Remote {
        /// The host's name in the placement.
        host: String,
        /// What went wrong.
        reason: String,
    },
    /// A host runs another build of lida than the launcher.
    #[error(
        "host `{host}` runs {remote}, this launcher is {local}: install this build there (its `lida` in the host's entry)"
    )]
    VersionMismatch {
        /// The host's name in the placement.
        host: String,
        /// What its `lida --version` said, and which binary.
        remote: String,
        /// What this launcher's `lida --version` says.
        local: String,
    },
    /// Interrupted (Ctrl-C); the children were stopped.
    #[error("interrupted; every component was stopped")]
    Interrupted,
    /// A message could not be decoded.
    #[error(transparent)]
    Decode(#[from] lida_transport::DecodeError),
    /// The metrics page could not be served.
    #[error(transparent)]
    Metrics(#[from] lida_metrics::MetricsError),
    /// Shared memory (iceoryx2) could not be set up.
    #[error(transparent)]
    Shm(#[from] lida_transport::frames::FrameError),
    /// A config an external component is given could not be read.
    #[error(transparent)]
    Config(#[from] Box<lida_config::ConfigError>),
}
