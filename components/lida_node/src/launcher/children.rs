//! The launcher's child processes: the command lines of a node process and of the recorder
//! (each carrying its share of the placement), starting them (on this host, or on another over
//! ssh: `ssh.rs`), and stopping them cleanly.

use super::ssh::SshHosts;
use super::{LaunchError, LaunchOptions};
use crate::frames::FramesMode;
use std::process::{Child, Command, Stdio};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How often [`Children::stop`] repeats its request while children are still up.
const ASK_AGAIN: Duration = Duration::from_millis(250);

/// The node processes started, by the components they hold, and the recorder. Dropping it
/// kills what is left.
#[derive(Default)]
pub(super) struct Children {
    pub(super) children: Vec<(String, Child)>,
    pub(super) recorder: Option<Child>,
    /// The Foxglove viewer (`lida view`).
    pub(super) viewer: Option<Child>,
    /// How the node processes were started (to start them again): the executable,
    /// their CPUs, and each one's components and arguments.
    pub(super) nodes: Option<NodeCommands>,
    /// The ssh connections to the other hosts (closed when this is dropped, after the
    /// children).
    pub(super) ssh: Option<SshHosts>,
    /// The threads copying each remote node's output here, by its components.
    streams: Vec<(String, Vec<JoinHandle<()>>)>,
    /// The external components started over ssh, with their hosts.
    remote_externals: Vec<(String, String)>,
}

/// The command lines of the node processes.
pub(super) struct NodeCommands {
    pub(super) exe: std::path::PathBuf,
    pub(super) cpus: Option<Vec<usize>>,
    /// Local ones: components and arguments.
    pub(super) commands: Vec<(String, Vec<String>)>,
    /// Those started over ssh.
    pub(super) remote: Vec<RemoteCommand>,
}

/// A node process started on another host over ssh.
pub(super) struct RemoteCommand {
    /// The host's name in the placement.
    pub(super) host: String,
    /// Its components, comma-separated.
    pub(super) components: String,
    /// Its `lida` arguments (no file paths: its run comes on its standard input).
    pub(super) args: Vec<String>,
}

impl NodeCommands {
    /// The host a node process of `components` was started on over ssh.
    fn remote_host(&self, components: &str) -> Option<&str> {
        self.remote
            .iter()
            .find(|r| r.components == components)
            .map(|r| r.host.as_str())
    }
}

impl Children {
    /// The recorder's exit status, if it has exited.
    pub(super) fn recorder_exited(&mut self) -> Option<String> {
        let status = self.recorder.as_mut()?.try_wait().ok()??;
        Some(status.to_string())
    }

    /// Adds the process of external component `name`, started over ssh on `host` (its
    /// output copied here by `streams`).
    pub(super) fn add_remote(
        &mut self,
        name: &str,
        host: &str,
        child: Child,
        streams: Vec<JoinHandle<()>>,
    ) {
        self.children.push((name.to_owned(), child));
        self.streams.push((name.to_owned(), streams));
        self.remote_externals
            .push((name.to_owned(), host.to_owned()));
    }

    /// The host a process of `components` (a node's, or an external's) was started on over
    /// ssh.
    pub(super) fn remote_host(&self, components: &str) -> Option<String> {
        let node = self.nodes.as_ref().and_then(|n| n.remote_host(components));
        let external = || {
            let found = self.remote_externals.iter().find(|(n, _)| n == components);
            found.map(|(_, host)| host.as_str())
        };
        node.or_else(external).map(str::to_owned)
    }

    /// The group whose process has exited, with its status (for one on another host: that
    /// its ssh session ended, naming the host).
    pub(super) fn exited(&mut self) -> Option<(String, String)> {
        for index in 0..self.children.len() {
            let (name, child) = &mut self.children[index];
            if let Ok(Some(status)) = child.try_wait() {
                let name = name.clone();
                let status = match self.remote_host(&name) {
                    Some(host) => {
                        // What it said last, before the failure is reported.
                        drain_streams(&mut self.streams, &name);
                        format!("its ssh session to host `{host}` ended: {status}")
                    }
                    None => status.to_string(),
                };
                return Some((name, status));
            }
        }
        None
    }

    /// Kills every node process (not the recorder) and waits for them.
    pub(super) fn kill_nodes(&mut self) {
        for (_, child) in &mut self.children {
            let _ = child.kill();
            let _ = child.wait();
        }
        self.children.clear();
    }

    /// Starts the node processes again (here and over ssh), as they were started first.
    pub(super) fn respawn_nodes(&mut self) -> Result<(), LaunchError> {
        let Some(nodes) = &self.nodes else {
            return Ok(());
        };
        for (components, args) in &nodes.commands {
            let child = spawn(&nodes.exe, args, nodes.cpus.as_deref())?;
            self.children.push((components.clone(), child));
        }
        for remote in &nodes.remote {
            let Some(ssh) = &self.ssh else { break };
            let (child, streams) =
                ssh.spawn(&remote.host, &remote.components, &remote.args, None)?;
            self.children.push((remote.components.clone(), child));
            self.streams.push((remote.components.clone(), streams));
        }
        Ok(())
    }

    /// Waits up to `grace` for every child, calling `ask` (which tells them to stop) at once
    /// and again every [`ASK_AGAIN`] (a node still starting up may have missed it), then kills
    /// the rest, naming each in a warning (not a failure: the run's results are in). Returns
    /// the children that exited with an error.
    pub(super) fn stop(&mut self, grace: Duration, ask: impl Fn()) -> Vec<(String, String)> {
        let deadline = Instant::now() + grace;
        let mut failures = Vec::new();
        ask();
        let mut asked = Instant::now();
        for (name, child) in &mut self.children {
            loop {
                match child.try_wait() {
                    Ok(Some(status)) => {
                        if !status.success() {
                            failures.push((name.clone(), status.to_string()));
                        }
                        break;
                    }
                    Ok(None) if Instant::now() < deadline => {
                        if asked.elapsed() >= ASK_AGAIN {
                            ask();
                            asked = Instant::now();
                        }
                        std::thread::sleep(Duration::from_millis(10))
                    }
                    // Its results are in (the run is over or failed already): killed, named,
                    // and not the run's failure.
                    _ => {
                        let seconds = grace.as_secs_f64();
                        tracing::warn!(
                            "`{name}` did not stop within {seconds} s of control/stop: killed"
                        );
                        let _ = child.kill();
                        let _ = child.wait();
                        break;
                    }
                }
            }
        }
        self.children.clear();
        failures
    }
}

/// Waits a moment (at most 1 s) for the output threads of the remote node `name` to copy the
/// rest of what it said.
fn drain_streams(streams: &mut Vec<(String, Vec<JoinHandle<()>>)>, name: &str) {
    let deadline = Instant::now() + Duration::from_secs(1);
    for (_, threads) in streams.iter().filter(|(n, _)| n == name) {
        while threads.iter().any(|t| !t.is_finished()) && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(10));
        }
    }
    streams.retain(|(n, threads)| n != name || threads.iter().any(|t| !t.is_finished()));
}

impl Drop for Children {
    fn drop(&mut self) {
        let nodes = self.children.iter_mut().map(|(_, child)| child);
        for child in nodes
            .chain(self.recorder.as_mut())
            .chain(self.viewer.as_mut())
        {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

/// Starts `exe args` as a child, with no standard input, on `cpus` if given.
pub(super) fn spawn(
    exe: &std::path::Path,
    args: &[String],
    cpus: Option<&[usize]>,
) -> Result<Child, LaunchError> {
    let mut command = Command::new(exe);
    command.args(args).stdin(Stdio::null());
    if let Some(cpus) = cpus {
        super::cpus::pin(&mut command, cpus);
    }
    command.spawn().map_err(|e| LaunchError::Spawn {
        what: args
            .first()
            .map_or("a child".into(), |a| format!("`lida {a}`")),
        command: format!("{} {}", exe.display(), args.join(" ")),
        dir: std::env::current_dir()
            .map_or_else(|e| format!("? ({e})"), |d| d.display().to_string()),
        reason: e.to_string(),
    })
}

/// How long an observer (the recorder, the viewer) may go without using any CPU before the
/// launcher asks it to stop, and after that before it is killed. It is never cut off while it
/// works: on a loaded machine a recorder catching up may need much longer than the run did.
const OBSERVER_IDLE: Duration = Duration::from_secs(10);

/// Lets the recorder finish its file (or the viewer its clients' queues): it stops by itself
/// after the report, and the launcher waits for it as long as it keeps working (its CPU time
/// grows). An interrupted or failed run's recorder, or one that stopped working, is asked to
/// stop as Ctrl-C would, then killed if it still stops working. `Err` says why it did not
/// finish by itself with success: the file then misses what it had not written.
pub(super) fn finish_recorder(child: &mut Child, completed: bool) -> Result<(), String> {
    let pid = child.id();
    if completed && let Some(done) = wait_while_working(child, pid) {
        return done;
    }
    let _ = Command::new("kill")
        .args(["-INT", &pid.to_string()])
        .stderr(Stdio::null())
        .status();
    if let Some(done) = wait_while_working(child, pid) {
        return match (completed, done) {
            (true, Ok(())) => Err("it stopped working and had to be interrupted".into()),
            (_, done) => done,
        };
    }
    let _ = child.kill();
    let _ = child.wait();
    Err(format!(
        "it did no work for {} s after being interrupted and was killed",
        OBSERVER_IDLE.as_secs()
    ))
}

/// Waits for `child` to exit while it keeps using CPU: `Some` with how it exited, `None` once
/// it has used none for [`OBSERVER_IDLE`].
fn wait_while_working(child: &mut Child, pid: u32) -> Option<Result<(), String>> {
    let mut last = (cpu_ticks(pid), Instant::now());
    loop {
        if let Ok(Some(status)) = child.try_wait() {
            return Some(match status.success() {
                true => Ok(()),
                false => Err(format!("it exited with {status}")),
            });
        }
        let ticks = cpu_ticks(pid);
        if ticks != last.0 {
            last = (ticks, Instant::now());
        } else if last.1.elapsed() >= OBSERVER_IDLE {
            return None;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// The CPU time (user and system, in clock ticks) process `pid` has used, from
/// `/proc/PID/stat` (`None` where it cannot be read: then only exiting counts as progress).
fn cpu_ticks(pid: u32) -> Option<u64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The fields after the command name (which may hold spaces, in parentheses): utime and
    // stime are the 12th and 13th of them.
    let fields: Vec<&str> = stat.rsplit_once(')')?.1.split_whitespace().collect();
    let field = |i: usize| fields.get(i)?.parse::<u64>().ok();
    Some(field(11)? + field(12)?)
}

/// The command line of the recorder of `run`: the configs and seed to store, and what of the
/// run it reads from shared memory (the frames, and the ports that travel there) rather than
/// from Zenoh, where the environment and those processes run on this host.
pub(super) fn recorder_args(
    options: &LaunchOptions,
    run: &str,
    endpoint: &str,
    frames: FramesMode,
) -> Vec<String> {
    let Some(path) = &options.record else {
        return Vec::new();
    };
    let args = [
        "record".to_owned(),
        "--run-id".into(),
        run.to_owned(),
        "-o".into(),
        path.display().to_string(),
        "--connect".into(),
        endpoint.to_owned(),
        "--agent".into(),
        options.agent.display().to_string(),
        "--world".into(),
        options.world.display().to_string(),
        "--seed".into(),
        options.protocol.seed.to_string(),
        "--announce".into(),
    ];
    args.into_iter()
        // A run that may rewind: the recorder holds the newest trials back, to drop the part
        // rewound.
        .chain(options.restart.restart.then(|| "--hold-trials".to_owned()))
        .chain(graph_args(options))
        .chain(zenoh_config_args(options))
        .chain(shm_args(options, frames, &|_| true))
        .collect()
}

/// What an observer (the recorder, the viewer) of this host reads from shared memory rather
/// than Zenoh, as its arguments: the frames, where the environment runs here with frames over
/// shared memory, and the ports `wanted` of those carried there (so that the nodes' Zenoh
/// publications of them have no subscriber to send to).
fn shm_args(
    options: &LaunchOptions,
    frames: FramesMode,
    wanted: &dyn Fn(&str) -> bool,
) -> Vec<String> {
    let graph = &options.graph;
    let shm = frames == FramesMode::Shm
        && options.placement.host_of(graph.environment_name()) == Some("local");
    let mut args: Vec<String> = shm.then(|| "--shm-frames".to_owned()).into_iter().collect();
    let ports: Vec<String> = options
        .placement
        .local_shm_ports(graph)
        .iter()
        .map(ToString::to_string)
        .filter(|port| wanted(port))
        .collect();
    if !ports.is_empty() {
        args.extend(["--shm-ports".to_owned(), ports.join(",")]);
    }
    args
}

/// The command line of the Foxglove viewer of `run`: `lida view` joined to the run, announcing
/// itself once subscribed, with the launch's further arguments.
pub(super) fn viewer_args(
    options: &LaunchOptions,
    run: &str,
    endpoint: &str,
    frames: FramesMode,
) -> Vec<String> {
    // The SMS's output is all it draws of what travels over shared memory.
    let sms = options.graph.learner_name();
    let output = format!("{sms}/{}", lida_graph::ports::SMS_OUTPUT.name);
    let head = [
        "view".to_owned(),
        "--run-id".into(),
        run.to_owned(),
        "--connect".into(),
        endpoint.to_owned(),
        "--announce".into(),
        "--agent".into(),
        options.agent.display().to_string(),
        "--world".into(),
        options.world.display().to_string(),
    ];
    head.into_iter()
        .chain(graph_args(options))
        .chain(zenoh_config_args(options))
        .chain(options.view.iter().flatten().cloned())
        .chain(shm_args(options, frames, &|port| port == output))
        .collect()
}

/// The command line of node process `index` of the placement: its components, the run, and
/// its share of the wiring (frames, shared-memory peers, polling for `spin_us`, `None`: the
/// node's default).
pub(super) fn node_args(
    options: &LaunchOptions,
    index: usize,
    run: &str,
    endpoint: &str,
    session_role: &str,
    spin_us: Option<u64>,
) -> Vec<String> {
    let group = &options.placement.processes[index];
    let frames = options.placement.frames_mode(&options.graph);
    let peers = options.placement.wiring(&options.graph, index).shm_peers;
    let mut args = vec![
        "node".to_owned(),
        group.components.join(","),
        "--agent".into(),
        options.agent.display().to_string(),
        "--world".into(),
        options.world.display().to_string(),
        "--run-id".into(),
        run.to_owned(),
        "--connect".into(),
        endpoint.to_owned(),
        "--frames".into(),
        frames.name().into(),
        "--session".into(),
        session_role.into(),
    ];
    if !peers.is_empty() {
        args.extend(["--shm-peers".to_owned(), peers.join(",")]);
    }
    args.extend(graph_args(options));
    args.extend(zenoh_config_args(options));
    args.extend([
        "--peer-timeout".to_owned(),
        options.peer_timeout.as_secs_f64().to_string(),
    ]);
    if let Some(us) = spin_us {
        args.extend(["--spin-us".to_owned(), us.to_string()]);
    }
    if !options.metrics.on {
        args.push("--no-metrics".into()); // metrics
    }
    args
}

/// The arguments of node process `index` started over ssh: [`node_args`] without the files
/// (agent, world, graph, Zenoh config), which it is given on its standard input instead.
pub(super) fn remote_node_args(
    options: &LaunchOptions,
    index: usize,
    run: &str,
    endpoint: &str,
    spin_us: Option<u64>,
) -> Vec<String> {
    let local = node_args(options, index, run, endpoint, "client", spin_us);
    let files = ["--agent", "--world", "--graph", "--zenoh-config"];
    let mut args = Vec::with_capacity(local.len());
    let mut words = local.into_iter();
    while let Some(word) = words.next() {
        if files.contains(&word.as_str()) {
            words.next();
        } else {
            args.push(word);
        }
    }
    args.push("--run-stdin".into());
    args
}

/// `--graph FILE` when the run's graph is not the built-in default.
fn graph_args(options: &LaunchOptions) -> Vec<String> {
    options
        .graph_file
        .iter()
        .flat_map(|f| ["--graph".to_owned(), f.display().to_string()])
        .collect()
}

/// `--zenoh-config FILE` when the run's sessions have a config (credentials, TLS).
fn zenoh_config_args(options: &LaunchOptions) -> Vec<String> {
    options
        .zenoh_config
        .iter()
        .flat_map(|f| ["--zenoh-config".to_owned(), f.display().to_string()])
        .collect()
}
