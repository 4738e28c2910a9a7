//! The launcher: embeds a Zenoh router on loopback, starts the graph as child processes (one
//! per placement group), waits for every component's liveliness token, starts the run, follows
//! it, and stops every child cleanly — at the end, on an interrupt, or when a component dies
//! (noticed through its liveliness token).

use crate::node::NodeStats;
use lida_graph::{Graph, PortRef, ports};
use lida_runtime::RunReport;
use lida_transport::session::{concrete_endpoint, free_loopback_endpoint};
use lida_transport::{Mode, SessionOptions, TransportError, decode, keys};
use std::sync::atomic::AtomicBool;
use std::sync::mpsc;
use std::time::{Duration, Instant};
use zenoh::sample::SampleKind;
use zenoh::{Session, Wait};

mod children;
pub mod cpus;
mod external;
mod follow;
mod metrics;
mod options;
mod restart;
mod sms;
mod ssh;
mod supervise;

use children::{
    Children, NodeCommands, RemoteCommand, finish_recorder, node_args, recorder_args,
    remote_node_args, spawn, viewer_args,
};
pub use cpus::{CpuPlan, allowed_cpus};
pub use external::{
    AGENT_VAR, COMPONENT_VAR, ENDPOINT_VAR, INPUTS_VAR, OUTPUTS_VAR, RUN_ID_VAR, ZENOH_CONFIG_VAR,
};
pub(crate) use external::{RunEnv, spawn as spawn_external};
use follow::follow;
pub use metrics::MetricsOptions;
pub use options::{
    DEFAULT_ENDPOINT, DEFAULT_PEER_TIMEOUT, DEFAULT_STALL_TIMEOUT, LAUNCHER, LaunchError,
    LaunchObserver, LaunchOptions, RECORDER, VIEWER,
};
pub use restart::RestartOptions;
use sms::read_sms_outputs;
pub use ssh::SSH_COMMAND_VAR;

/// What the launcher hears while it follows a run (raw payloads: decoded where handled).
enum LaunchEvent {
    /// A participant's liveliness token appeared.
    Alive(String),
    /// A participant's liveliness token went away.
    Dead(String),
    /// An SMS output (`sms/output`).
    Sms(Vec<u8>),
    /// The end of a trial (`environment/trial`).
    Trial(Vec<u8>),
    /// The run's report (`environment/report`).
    Report(Vec<u8>),
    /// A node's stats (`*/stats`), sent as it stops.
    Stats(Vec<u8>),
    /// A component's checkpoint at a trial's start (`<component>/checkpoint`).
    Checkpoint(String, Vec<u8>),
    /// A learning-rate switch the SMS applied (`sms/learning_rate/applied`).
    Applied(Vec<u8>),
    /// A live parameter change an instance made (`<instance>/param/applied`).
    Param(Vec<u8>),
    /// Why a component failed (`<component>/@failure`).
    Failure(Vec<u8>),
}

/// The output wired to the environment's command input (the SMS's, in the paper's graph): its
/// messages carry every cycle's command and reward.
pub(super) fn command_source(graph: &Graph) -> PortRef {
    graph.command_source().cloned().unwrap_or_else(|| PortRef {
        component: graph.learner_name().to_owned(),
        port: ports::SMS_OUTPUT.name.to_owned(),
    })
}

/// Opens the embedded router at `listen`, or at [`DEFAULT_ENDPOINT`], or at a free port if that
/// one is taken; returns it with the endpoint it listens on.
pub fn open_router(listen: Option<&str>) -> Result<(Session, String), TransportError> {
    open_router_leased(listen, None)
}

/// [`open_router`], announcing `lease` (`None`: Zenoh's default).
fn open_router_leased(
    listen: Option<&str>,
    lease: Option<Duration>,
) -> Result<(Session, String), TransportError> {
    let options = |endpoint: &str| SessionOptions {
        mode: Mode::Router,
        listen: vec![endpoint.to_owned()],
        connect: Vec::new(),
        config_file: None,
        config_text: None,
        lease,
    };
    if let Some(endpoint) = listen {
        // The nodes are told this endpoint: "port 0" becomes the port the router listens on.
        let endpoint = concrete_endpoint(endpoint)?;
        return Ok((lida_transport::open(&options(&endpoint))?, endpoint));
    }
    match lida_transport::open(&options(DEFAULT_ENDPOINT)) {
        Ok(s) => Ok((s, DEFAULT_ENDPOINT.to_owned())),
        Err(e) => {
            tracing::info!("{DEFAULT_ENDPOINT} is taken ({e}); listening on a free port");
            let endpoint = free_loopback_endpoint()?;
            Ok((lida_transport::open(&options(&endpoint))?, endpoint))
        }
    }
}

fn subscribe(
    session: &Session,
    key: String,
    tx: mpsc::Sender<LaunchEvent>,
    wrap: fn(Vec<u8>) -> LaunchEvent,
) -> Result<zenoh::pubsub::Subscriber<()>, TransportError> {
    session
        .declare_subscriber(&key)
        .callback(move |sample| {
            let _ = tx.send(wrap(sample.payload().to_bytes().into_owned()));
        })
        .wait()
        .map_err(|e| TransportError::declare("subscriber", &key, e))
}

/// What `--restart` and checkpoints cannot do yet, refused before anything starts.
fn check_restart(options: &LaunchOptions) -> Result<(), LaunchError> {
    if options.restart.checkpoints()
        && (options.in_process
            || options.graph.externals().next().is_some()
            || options.protocol.free_run.is_some())
    {
        return Err(LaunchError::Checkpoint(
            "restarts and checkpoints need a lockstep run of built-in components only \
             (no external components, no free-run)"
                .into(),
        ));
    }
    Ok(())
}

/// The launcher's session and the endpoint its children connect to.
fn open_session(options: &LaunchOptions) -> Result<(Session, String), LaunchError> {
    Ok(match &options.connect {
        // An existing router (e.g. zenohd for a multi-host run): join it as a peer (as a
        // client with credentials: a peer would take gossiped links it cannot authenticate).
        Some(router) => {
            let mut session = match options.zenoh_config {
                Some(_) => SessionOptions::client(vec![router.clone()]),
                None => SessionOptions::peer(vec![router.clone()]),
            };
            session.config_file.clone_from(&options.zenoh_config);
            session.lease = Some(options.peer_timeout);
            (lida_transport::open(&session)?, router.clone())
        }
        None => open_router_leased(options.listen.as_deref(), Some(options.peer_timeout))?,
    })
}

/// Launches the graph, runs the protocol and stops everything. Returns the run's report, as
/// the environment node accounted it.
pub fn launch(
    options: &LaunchOptions,
    observer: &mut dyn LaunchObserver,
    interrupted: &AtomicBool,
) -> Result<Launched, LaunchError> {
    let started = Instant::now();
    let run = options.protocol.run_id.as_str().to_owned();
    check_restart(options)?;
    let (session, endpoint) = open_session(options)?;
    let _metrics = metrics::serve(&options.metrics, &session, &run)?; // metrics
    let (tx, rx) = mpsc::channel();
    let _presence = LauncherPresence::declare(&session, &run, tx.clone())?;
    // A killed earlier run may have left iceoryx2 resources behind.
    match lida_transport::frames::cleanup_stale() {
        Ok(0) => {}
        Ok(n) => tracing::info!("removed {n} stale iceoryx2 node(s)"),
        Err(e) => tracing::warn!("iceoryx2 cleanup: {e}"),
    }
    let _followed = Followed::subscribe(options, &session, tx)?;
    let (mut children, in_process) = start_children(options, &endpoint)?;
    let _described = describe_externals(options, &session, &children)?;
    let bus = follow::Bus {
        options,
        session: &session,
        endpoint: &endpoint,
        rx: &rx,
        interrupted,
        started,
    };
    let result = follow(&bus, &mut children, observer);
    // The recorder drains the bus first, while every node is still up (a node that exits may
    // take its last messages in flight with it).
    let recording = children
        .recorder
        .take()
        .map(|mut child| finish_recorder(&mut child, result.is_ok()));
    if let Some(Err(why)) = &recording {
        tracing::error!("the recorder did not finish its file: {why}");
    }
    if let Some(mut child) = children.viewer.take()
        && let Err(why) = finish_recorder(&mut child, result.is_ok())
    {
        tracing::warn!("the viewer did not finish: {why}");
    }
    // Stop: tell every node, give them a moment, then make sure.
    let stop_key = crate::node::control_key(&run, "stop");
    let ask = || {
        let _ = session.put(&stop_key, Vec::<u8>::new()).wait();
    };
    let mut failures = children.stop(Duration::from_secs(5), ask);
    if let Some(nodes) = in_process {
        // Joined before the launcher's token goes: the nodes would take it as a dead launcher.
        if let Err(status) = nodes.stop(ask) {
            failures.push(("in-process components".into(), status));
        }
    }
    let outcome = result?;
    if let Some((components, status)) = failures.into_iter().next() {
        return Err(LaunchError::ChildFailed { components, status });
    }
    let mut report = outcome.report;
    let stats = collect_stats(&options.graph, &rx);
    report.dropped_messages += stats.iter().map(|s| s.dropped).sum::<u64>();
    Ok(Launched {
        report,
        stats,
        strangers: outcome.strangers,
        recording_lost: outcome.recording_lost,
        recording_unfinished: recording.and_then(Result::err),
    })
}

/// The launcher's own presence on the bus: its view of every participant's liveliness token
/// (as [`LaunchEvent::Alive`] and [`LaunchEvent::Dead`]) and its own token, which nodes watch.
struct LauncherPresence {
    _alive: zenoh::pubsub::Subscriber<()>,
    _token: zenoh::liveliness::LivelinessToken,
}

impl LauncherPresence {
    fn declare(
        session: &Session,
        run: &str,
        tx: mpsc::Sender<LaunchEvent>,
    ) -> Result<Self, LaunchError> {
        let alive_key = keys::alive_all(run);
        let alive = session
            .liveliness()
            .declare_subscriber(&alive_key)
            .history(true)
            .callback(move |sample| {
                let name = keys::component_of_alive(sample.key_expr().as_str()).to_owned();
                let _ = tx.send(match sample.kind() {
                    SampleKind::Put => LaunchEvent::Alive(name),
                    SampleKind::Delete => LaunchEvent::Dead(name),
                });
            })
            .wait()
            .map_err(|e| TransportError::declare("liveliness subscriber", &alive_key, e))?;
        let own = keys::alive(run, LAUNCHER);
        let token = session
            .liveliness()
            .declare_token(&own)
            .wait()
            .map_err(|e| TransportError::declare("liveliness token", &own, e))?;
        Ok(Self {
            _alive: alive,
            _token: token,
        })
    }
}

/// What the launcher follows of a run: the SMS's outputs (from shared memory when they travel
/// there: polled, so the SMS wakes no one for the launcher and its Zenoh copy has no
/// subscriber; else over Zenoh), the environment's trial ends and report, every stats message.
struct Followed {
    _sms_reader: Option<crate::node::Reader>,
    _subscribers: Vec<zenoh::pubsub::Subscriber<()>>,
}

impl Followed {
    fn subscribe(
        options: &LaunchOptions,
        session: &Session,
        tx: mpsc::Sender<LaunchEvent>,
    ) -> Result<Self, LaunchError> {
        let run = options.protocol.run_id.as_str();
        let graph = &options.graph;
        let env = graph.environment_name();
        let sms_output = command_source(graph);
        let mut subscribers = Vec::with_capacity(4);
        let mut sms_reader = None;
        if options
            .placement
            .local_shm_ports(graph)
            .contains(&sms_output)
        {
            sms_reader = Some(read_sms_outputs(run, &sms_output, tx.clone())?);
        } else {
            let key = keys::data(run, &sms_output.component, &sms_output.port);
            subscribers.push(subscribe(session, key, tx.clone(), LaunchEvent::Sms)?);
        }
        let followed = [
            (
                ports::ENVIRONMENT_TRIAL.name,
                env,
                LaunchEvent::Trial as fn(_) -> _,
            ),
            (ports::ENVIRONMENT_REPORT.name, env, LaunchEvent::Report),
            (ports::STATS_PORT, "*", LaunchEvent::Stats),
            (ports::PARAM_APPLIED_PORT, "*", LaunchEvent::Param),
        ];
        for (port, component, wrap) in followed {
            let key = keys::data(run, component, port);
            subscribers.push(subscribe(session, key, tx.clone(), wrap)?);
        }
        let failures = keys::failure_all(run);
        subscribers.push(subscribe(
            session,
            failures,
            tx.clone(),
            LaunchEvent::Failure,
        )?);
        if options.restart.restart {
            // The live switches the SMS applies, for a rewind to replay.
            let sms = graph.learner_name();
            let key = keys::data(run, sms, ports::APPLIED_PORT);
            subscribers.push(subscribe(session, key, tx.clone(), LaunchEvent::Applied)?);
        }
        if options.restart.checkpoints() {
            let key = keys::data(run, "*", ports::CHECKPOINT_PORT);
            let declared = session
                .declare_subscriber(&key)
                .callback(move |sample| {
                    let component = sample
                        .key_expr()
                        .as_str()
                        .split('/')
                        .nth(2)
                        .unwrap_or_default()
                        .to_owned();
                    let bytes = sample.payload().to_bytes().into_owned();
                    let _ = tx.send(LaunchEvent::Checkpoint(component, bytes));
                })
                .wait()
                .map_err(|e| TransportError::declare("subscriber", &key, e))?;
            subscribers.push(declared);
        }
        Ok(Self {
            _sms_reader: sms_reader,
            _subscribers: subscribers,
        })
    }
}

/// Starts the run's processes: the recorder first (the run starts only once its liveliness
/// token, declared after it subscribed, is up, so it misses nothing), the placement's local
/// node processes (or, in process, their threads; remote ones are printed for their hosts),
/// and the external components.
fn start_children(
    options: &LaunchOptions,
    endpoint: &str,
) -> Result<(Children, Option<InProcess>), LaunchError> {
    let run = options.protocol.run_id.as_str();
    let graph = &options.graph;
    // Across hosts, peers cannot reach each other's loopback links: everything goes through
    // the router.
    let local = options
        .placement
        .processes
        .iter()
        .all(|p| p.host == "local");
    let session_role = if local && options.zenoh_config.is_none() {
        "peer"
    } else {
        "client"
    };
    let mut children = Children::default();
    // The recorder and the viewer read every cycle: like the recorder, the viewer takes a CPU
    // away from the nodes' pollers wherever it runs, so it shares the recorder's own CPU.
    let mut cpus = CpuPlan::new(
        &allowed_cpus(),
        options.record.is_some() || options.view.is_some(),
        options.placement.recorder_has_own_core(),
    );
    if options.node_cpus.is_some() {
        cpus.nodes.clone_from(&options.node_cpus);
    }
    if let Some(plan) = cpus.describe() {
        tracing::info!("{plan}");
    }
    let spin_us = options.placement.spin_us.or(cpus.nodes_spin_us());
    let frames = options.placement.frames_mode(graph);
    if options.record.is_some() {
        let args = recorder_args(options, run, endpoint, frames);
        children.recorder = Some(spawn(&options.exe, &args, cpus.recorder.as_deref())?);
    }
    if options.view.is_some() {
        let args = viewer_args(options, run, endpoint, frames);
        children.viewer = Some(spawn(&options.exe, &args, cpus.recorder.as_deref())?);
    }
    let in_process = if options.in_process {
        Some(start_in_process(options, run, endpoint, spin_us)?)
    } else {
        let (commands, remote) = node_commands(options, endpoint, session_role, spin_us);
        children.ssh = ssh::connect(options, endpoint)?;
        children.nodes = Some(NodeCommands {
            exe: options.exe.clone(),
            cpus: cpus.nodes.clone(),
            commands,
            remote,
        });
        children.respawn_nodes()?;
        None
    };
    external::start_all(options, endpoint, &mut children)?;
    Ok((children, in_process))
}

/// The launcher answers `@describe` for each external component it started.
fn describe_externals(
    options: &LaunchOptions,
    session: &Session,
    children: &Children,
) -> Result<Vec<zenoh::query::Queryable<()>>, LaunchError> {
    let run = options.protocol.run_id.as_str();
    // The pid of a local one (a remote one's is on its host).
    let pid = |name: &str| {
        let child = children.children.iter().find(|(n, _)| n == name);
        child
            .filter(|_| children.remote_host(name).is_none())
            .map(|(_, c)| c.id())
    };
    let described = options.graph.externals().map(|(instance, _)| {
        external::describe(session, run, instance, pid(&instance.name)).map_err(LaunchError::from)
    });
    described.collect()
}

/// The node processes of the placement: the local ones' components and arguments, those
/// started over ssh; the command of a process on a host without an ssh entry (or `manual`) is
/// printed for someone to run there.
fn node_commands(
    options: &LaunchOptions,
    endpoint: &str,
    session_role: &str,
    spin_us: Option<u64>,
) -> (Vec<(String, Vec<String>)>, Vec<RemoteCommand>) {
    let run = options.protocol.run_id.as_str();
    let (mut local, mut remote) = (Vec::new(), Vec::new());
    for (index, group) in options.placement.processes.iter().enumerate() {
        if options.placement.is_external(&options.graph, index) {
            continue; // started by `external::start_all`
        }
        let components = group.components.join(",");
        if group.host == crate::placement::LOCAL_HOST {
            let args = node_args(options, index, run, endpoint, session_role, spin_us);
            local.push((components, args));
        } else if options.placement.ssh_host(&group.host).is_some() {
            remote.push(RemoteCommand {
                host: group.host.clone(),
                components,
                args: remote_node_args(options, index, run, endpoint, spin_us),
            });
        } else {
            let args = node_args(options, index, run, endpoint, session_role, spin_us);
            let command = format!("{} {}", options.exe.display(), args.join(" "));
            println!("on host {}: {command}", group.host);
        }
    }
    (local, remote)
}

/// The stats every built-in node sent before exiting (in the channel by now, or soon), in the
/// graph's order.
fn collect_stats(graph: &Graph, rx: &mpsc::Receiver<LaunchEvent>) -> Vec<NodeStats> {
    let mut stats = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(2);
    let builtins = graph
        .instances
        .iter()
        .filter(|i| i.kind().is_some())
        .count();
    while stats.len() < builtins && Instant::now() < deadline {
        // One per built-in component of the graph: anything else on a stats key is a stranger's.
        if let Ok(LaunchEvent::Stats(bytes)) = rx.recv_timeout(Duration::from_millis(20))
            && let Ok(s) = decode::<NodeStats>(ports::STATS_PORT, &bytes)
            && graph
                .instance(&s.component)
                .is_some_and(|i| i.kind().is_some())
            && !stats.iter().any(|t: &NodeStats| t.component == s.component)
        {
            stats.push(s);
        }
    }
    stats.sort_by_key(|s| graph.names().position(|n| n == s.component));
    stats
}

/// The built-in components of a launch run on threads of this process.
struct InProcess {
    thread: std::thread::JoinHandle<Result<(), crate::node::NodeError>>,
}

impl InProcess {
    /// Asks the nodes to stop (`ask`, repeated while they run) and joins them; their error,
    /// if they failed.
    fn stop(self, ask: impl Fn()) -> Result<(), String> {
        let deadline = Instant::now() + Duration::from_secs(5);
        while !self.thread.is_finished() && Instant::now() < deadline {
            ask();
            std::thread::sleep(Duration::from_millis(50));
        }
        if !self.thread.is_finished() {
            return Err("did not stop in time".into());
        }
        match self.thread.join() {
            Ok(Ok(())) => Ok(()),
            Ok(Err(e)) => Err(e.to_string()),
            Err(_) => Err("panicked".into()),
        }
    }
}

/// Starts the placement's first process on a thread of this process, connected to the
/// launcher's router at `endpoint`.
fn start_in_process(
    options: &LaunchOptions,
    run: &str,
    endpoint: &str,
    spin_us: Option<u64>,
) -> Result<InProcess, LaunchError> {
    let (agent, world) =
        lida_config::load_pair(&options.agent, &options.world).map_err(Box::new)?;
    let mut wiring = options.placement.wiring(&options.graph, 0);
    if let Some(us) = spin_us {
        wiring.spin = Duration::from_micros(us);
    }
    let components = options
        .placement
        .processes
        .first()
        .map(|p| p.components.clone())
        .unwrap_or_default();
    let session = SessionOptions::peer(vec![endpoint.to_owned()]);
    let run = run.to_owned();
    let thread = std::thread::spawn(move || {
        crate::process::run_process(
            &components,
            &run,
            &agent.config,
            &world.config,
            &session,
            &wiring,
            crate::process::Launcher::Here,
        )
    });
    Ok(InProcess { thread })
}

/// What a launch returns.
#[derive(Clone, Debug, PartialEq)]
pub struct Launched {
    /// The run's report, as the environment accounted it.
    pub report: RunReport,
    /// Per component: cycles processed and steps missed.
    pub stats: Vec<NodeStats>,
    /// Liveliness tokens under `lida/<run>/alive/` that were not the run's (a `lida topic`, a
    /// hand-started observer, a stranger): ignored.
    pub strangers: u64,
    /// The launched recorder died during the run: the recording misses the rest.
    pub recording_lost: bool,
    /// The launched recorder did not finish its file by itself after the run (why): the file
    /// misses what it had not written.
    pub recording_unfinished: Option<String>,
}
