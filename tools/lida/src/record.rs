//! Recording: the run info every recording carries, `lida inspect`, and `lida record` (a live
//! run's bus, to MCAP).

use crate::priority::{Priority, PriorityControl};
use anyhow::{Context, Result, anyhow};
use clap::Args;
use lida_config::Loaded;
use lida_core::SubstepFrame;
use lida_core::config::{AgentConfig, WorldConfig};
use lida_graph::{ComponentKind, Graph, PortRef, ports};
use lida_node::frames::{sensor_frame, substep_message};
use lida_node::launcher::DEFAULT_ENDPOINT;
use lida_record::{Recorder, RunInfo};
use lida_runtime::Protocol;
use lida_transport::frames::{FLAG_CYCLE, RawFrame};
use lida_transport::{SessionOptions, keys};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;
use zenoh::Wait;

/// The git revision of the working directory's checkout, if any.
fn git_revision() -> String {
    std::process::Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_owned())
        .unwrap_or_default()
}

/// What a recording says about its run.
pub fn run_info(
    protocol: &Protocol,
    agent: &Loaded<AgentConfig>,
    world: &Loaded<WorldConfig>,
    placement: &str,
) -> RunInfo {
    RunInfo {
        run_id: protocol.run_id.to_string(),
        seed: protocol.seed,
        agent_config: toml::to_string(&agent.config).unwrap_or_default(),
        world_config: toml::to_string(&world.config).unwrap_or_default(),
        git_revision: git_revision(),
        placement: placement.to_owned(),
    }
}

/// `lida inspect F.mcap`.
#[derive(Args, Debug)]
pub struct InspectArgs {
    /// The recording.
    file: PathBuf,
    /// Print as JSON.
    #[arg(long)]
    json: bool,
}

/// Runs `lida inspect`.
pub fn inspect(args: InspectArgs) -> Result<()> {
    let report = lida_record::inspect(&args.file).map_err(|e| anyhow!(e))?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    println!(
        "{}: {} messages on {} channels{}",
        args.file.display(),
        report.messages,
        report.channels.len(),
        if report.has_summary {
            ""
        } else {
            " (no summary: the recorder did not finish)"
        }
    );
    println!(
        "{:<52} {:<34} {:>8} {:>5} {:>24}",
        "channel", "schema", "messages", "gaps", "virtual time (s)"
    );
    for c in &report.channels {
        println!(
            "{:<52} {:<34} {:>8} {:>5} {:>11.2} – {:>10.2}",
            c.topic,
            c.schema,
            c.messages,
            c.gaps,
            c.time_range.0 as f64 * 1e-9,
            c.time_range.1 as f64 * 1e-9
        );
    }
    for (name, values) in &report.metadata {
        println!("metadata {name}:");
        for (k, v) in values {
            let first = v.lines().next().unwrap_or_default();
            let more = if v.lines().count() > 1 {
                format!(" … ({} lines)", v.lines().count())
            } else {
                String::new()
            };
            println!("  {k} = {first}{more}");
        }
    }
    Ok(())
}

/// `lida record`.
#[derive(Args, Debug)]
pub struct RecordArgs {
    /// The run to record.
    #[arg(long)]
    run_id: String,
    /// Output file.
    #[arg(short, long)]
    output: PathBuf,
    /// Zenoh endpoint of the run's router.
    #[arg(long, default_value = DEFAULT_ENDPOINT)]
    connect: Vec<String>,
    /// The run's agent config, to store in the recording (optional).
    #[arg(long, requires = "world")]
    agent: Option<PathBuf>,
    /// The run's world config, to store in the recording (optional).
    #[arg(long, requires = "agent")]
    world: Option<PathBuf>,
    /// The run's seed, to store in the recording.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Read the frames (substep and cycle frames) from the run's iceoryx2 shared memory instead
    /// of Zenoh (the environment runs on this host with frames over shared memory; `lida launch
    /// --record` says so). Over Zenoh the substeps arrive on `environment/substeps`.
    #[arg(long)]
    shm_frames: bool,
    /// Ports to read from the run's iceoryx2 shared memory instead of Zenoh, comma-separated
    /// `component/port` (`lida launch --record` passes those its placement puts there). Their
    /// publishers then have no Zenoh subscriber to send to. With it, the recorder subscribes on
    /// Zenoh to the other ports of the component graph and the stats, not to every key of the run.
    /// A recorder killed while reading shared memory leaves full buffers that block the run's
    /// publishers until its dead iceoryx2 node is removed: `lida launch` does that at once.
    #[arg(long, value_delimiter = ',')]
    shm_ports: Vec<String>,
    /// The run's component graph (default: the paper's, built in): which ports there are.
    #[arg(long)]
    graph: Option<PathBuf>,
    /// How the recorder shares the CPU with the run: `background` (the default) takes only CPU
    /// time nothing else wants while it keeps up, and nice 19 while it catches up; `low` is
    /// nice 19 throughout. The run's publishers wait for a recorder that falls behind rather
    /// than drop messages.
    #[arg(long, value_enum, default_value_t = Priority::Background)]
    priority: Priority,
}

/// How often the live recorder drains what its subscription received.
const DRAIN_PERIOD: Duration = Duration::from_millis(5);

/// Runs `lida record` until Ctrl-C (or until the run's environment publishes its report).
pub fn record(args: RecordArgs) -> Result<()> {
    // Before any thread starts, so that every thread of the recorder inherits it.
    let mut priority = PriorityControl::start(args.priority);
    // A peer: declarations and tokens reach each node over one direct link, in order, so a
    // node that has seen the recorder's token also knows its subscription.
    let session = lida_transport::open(&SessionOptions::peer(args.connect.clone()))
        .with_context(|| format!("connecting to {:?}", args.connect))?;
    let mut info = RunInfo {
        run_id: args.run_id.clone(),
        seed: args.seed,
        placement: "distributed (lida record)".into(),
        git_revision: git_revision(),
        ..RunInfo::default()
    };
    if let (Some(agent), Some(world)) = (&args.agent, &args.world) {
        let (agent, world) = lida_config::load_pair(agent, world)?;
        info.agent_config = toml::to_string(&agent.config).unwrap_or_default();
        info.world_config = toml::to_string(&world.config).unwrap_or_default();
    }
    let mut recorder = Recorder::create(&args.output, &info)?;
    let (tx, rx) = std::sync::mpsc::channel::<(String, Vec<u8>)>();
    let key = keys::run_all(&args.run_id);
    let graph = lida_config::graph_or_default(args.graph.as_deref())?.config;
    let shm_ports = parse_ports(&graph, &args.shm_ports)?;
    let zenoh_keys = if shm_ports.is_empty() && !args.shm_frames {
        vec![key.clone()]
    } else {
        keys_not_on_shm(&args.run_id, &graph, &shm_ports, args.shm_frames)
    };
    let mut subscribers = Vec::with_capacity(zenoh_keys.len());
    for key in &zenoh_keys {
        let tx = tx.clone();
        let subscriber = session
            .declare_subscriber(key)
            .callback(move |s| {
                let _ = tx.send((
                    s.key_expr().as_str().to_owned(),
                    s.payload().to_bytes().into_owned(),
                ));
            })
            .wait()
            .map_err(|e| anyhow!("subscribe {key}: {e}"))?;
        subscribers.push(subscriber);
    }
    drop(tx);
    let port_names: Vec<(&str, &str)> = shm_ports
        .iter()
        .map(|p| (p.component.as_str(), p.port.as_str()))
        .collect();
    let port_keys: Vec<String> = port_names
        .iter()
        .map(|(k, p)| keys::data(&args.run_id, k, p))
        .collect();
    let ports = if shm_ports.is_empty() {
        None
    } else {
        Some(
            lida_transport::ports::ShmInbox::open_polling(&args.run_id, &port_names)
                .map_err(|e| anyhow!("ports over iceoryx2: {e}"))?,
        )
    };
    let frames = if args.shm_frames {
        Some(
            lida_transport::frames::FrameSubscriber::open_polling(&args.run_id)
                .map_err(|e| anyhow!("substep frames over iceoryx2: {e}"))?,
        )
    } else {
        None
    };
    let run_id = lida_core::RunId::new(args.run_id.clone());
    let environment = graph.name_of(ComponentKind::Environment);
    let substeps_key = keys::data(&args.run_id, environment, ports::ENVIRONMENT_SUBSTEPS.name);
    let frame_key = keys::data(&args.run_id, environment, ports::ENVIRONMENT_FRAME.name);
    // Announce only once subscribed: a launcher waits for this token before starting the run.
    let alive = keys::alive(&args.run_id, "recorder");
    let _token = session
        .liveliness()
        .declare_token(&alive)
        .wait()
        .map_err(|e| anyhow!("token {alive}: {e}"))?;
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed))
        .context("installing the Ctrl-C handler")?;
    let report_key = keys::data(&args.run_id, environment, ports::ENVIRONMENT_REPORT.name);
    eprintln!(
        "recording {key} to {} (Ctrl-C to stop)",
        args.output.display()
    );
    // After the report, messages of the last cycle may still be on their way from other
    // publishers (no order holds across publishers): drain until the bus is quiet.
    // The loop wakes on a timer and drains whatever arrived, rather than on every message: a
    // blocking receive would wake this thread ~11 times a cycle, on cores the run needs.
    let mut reported = false;
    let mut quiet_since = std::time::Instant::now();
    while !stop.load(Ordering::Relaxed) {
        std::thread::sleep(DRAIN_PERIOD);
        let mut drained = 0usize;
        loop {
            match rx.try_recv() {
                Ok((key, payload)) => {
                    drained += 1;
                    if key.contains("/control/") {
                        continue;
                    }
                    if key == substeps_key {
                        // Raw frames (Zenoh placement): recorded as JSON like every message.
                        // A replay republishes them as JSON: kept as they are.
                        match RawFrame::from_bytes(&payload) {
                            Ok(raw) => recorder.write_substep(&substep_message(&raw, &run_id))?,
                            Err(_) if serde_json::from_slice::<SubstepFrame>(&payload).is_ok() => {
                                recorder.write(&key, None, &payload)?
                            }
                            Err(e) => {
                                tracing::warn!("{key}: not a substep frame, not recorded: {e}")
                            }
                        }
                        continue;
                    }
                    recorder.write(&key, None, &payload)?;
                    reported |= key == report_key;
                }
                Err(std::sync::mpsc::TryRecvError::Empty) => break,
                Err(std::sync::mpsc::TryRecvError::Disconnected) => {
                    // Cannot happen while the subscriber lives; finish the file anyway.
                    stop.store(true, Ordering::Relaxed);
                    break;
                }
            }
        }
        if let Some(ports) = &ports {
            let mut written = Ok(());
            drained += ports
                .drain(&mut |index, payload| {
                    if written.is_ok() {
                        written = recorder.write(&port_keys[index], None, payload);
                    }
                })
                .map_err(|e| anyhow!("ports over iceoryx2: {e}"))?;
            written?;
        }
        if let Some(frames) = &frames {
            while let Some(raw) = frames
                .try_receive()
                .map_err(|e| anyhow!("substep frames over iceoryx2: {e}"))?
            {
                if raw.flags & FLAG_CYCLE == 0 {
                    recorder.write_substep(&substep_message(&raw, &run_id))?;
                } else {
                    // The cycle frame carries every field exactly: its JSON is the bytes
                    // the environment puts on Zenoh.
                    let frame = sensor_frame(&raw, &run_id);
                    let json = lida_transport::encode(&frame);
                    recorder.write_frame(&frame_key, &frame, &json)?;
                }
            }
        }
        priority.drained(drained);
        if drained > 0 {
            quiet_since = std::time::Instant::now();
        } else if reported && quiet_since.elapsed() >= Duration::from_millis(300) {
            break;
        }
    }
    let n = recorder.finish()?;
    let cpus: Vec<String> = lida_node::launcher::allowed_cpus()
        .iter()
        .map(usize::to_string)
        .collect();
    eprintln!(
        "recorded {n} messages to {} ({:.1} µs of CPU a message, on CPU {})",
        args.output.display(),
        process_cpu_time().as_secs_f64() * 1e6 / n.max(1) as f64,
        cpus.join(",")
    );
    Ok(())
}

/// The CPU time (user and system) this process has used so far.
fn process_cpu_time() -> Duration {
    // SAFETY: an all-zero rusage is valid, and getrusage only writes into it.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: `usage` is a valid rusage for getrusage to fill.
    if unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut usage) } != 0 {
        return Duration::ZERO;
    }
    let time = |t: libc::timeval| Duration::new(t.tv_sec as u64, t.tv_usec as u32 * 1000);
    time(usage.ru_utime) + time(usage.ru_stime)
}

/// `component/port` names to the graph's ports; an unknown one is an error naming it.
fn parse_ports(graph: &Graph, names: &[String]) -> Result<Vec<PortRef>> {
    names
        .iter()
        .map(|name| {
            let (component, port) = name.split_once('/').unwrap_or((name, ""));
            let port = PortRef {
                component: component.to_owned(),
                port: port.to_owned(),
            };
            graph
                .output(&port)
                .map(|_| port)
                .ok_or_else(|| anyhow!("--shm-ports: `{name}` is no component/port of the graph"))
        })
        .collect()
}

/// The keys a recorder reading `shm` (and, with `frames`, the frames) from shared memory
/// subscribes to on Zenoh: every other port of the graph, the environment's substep frames
/// and every component's stats.
fn keys_not_on_shm(run: &str, graph: &Graph, shm: &[PortRef], frames: bool) -> Vec<String> {
    let environment = graph.name_of(ComponentKind::Environment);
    let substeps = ports::ENVIRONMENT_SUBSTEPS.name;
    let mut keys: Vec<String> = graph
        .instances
        .iter()
        .flat_map(|i| {
            i.outputs.iter().map(|o| PortRef {
                component: i.name.clone(),
                port: o.port.clone(),
            })
        })
        .filter(|port| {
            let frame = port.component == environment && port.port == ports::ENVIRONMENT_FRAME.name;
            let substep = port.component == environment && port.port == substeps;
            let from_shm = shm.contains(port) || (frames && frame) || substep;
            !from_shm
        })
        .map(|p| keys::data(run, &p.component, &p.port))
        .collect();
    if !frames {
        keys.push(keys::data(run, environment, substeps));
    }
    keys.push(keys::data(run, "*", ports::STATS_PORT));
    keys
}

/// `lida replay F.mcap --verify`.
#[derive(Args, Debug)]
pub struct ReplayArgs {
    /// The recording.
    file: PathBuf,
    /// Rebuild the agent from the recorded configs, feed it the recorded frames and check every
    /// motor command and reward update against the recording.
    #[arg(long)]
    verify: bool,
    /// Republishing: speed relative to the recorded virtual time (0: as fast as possible).
    #[arg(long, default_value_t = 1.0)]
    speed: f64,
    /// Republishing: the new run id (default: a fresh one).
    #[arg(long)]
    run_id: Option<String>,
    /// Republishing: where the embedded router listens (default as `lida launch`).
    #[arg(long)]
    listen: Option<String>,
    /// Republishing: wait this long before the first message, so that subscribers can join.
    #[arg(long, default_value_t = 1000)]
    delay_ms: u64,
}

/// Runs `lida replay`.
pub fn replay(args: ReplayArgs) -> Result<()> {
    if !args.verify {
        return republish(&args);
    }
    let v = lida_record::verify(&args.file).map_err(|e| anyhow!(e))?;
    match v.divergence {
        None => {
            println!(
                "verified {} cycles: every motor command and reward update equals the recording",
                v.cycles
            );
            Ok(())
        }
        Some(d) => anyhow::bail!(
            "diverged at trial {} step {} (after {} equal cycles): field `{}` recorded {} recomputed {}",
            d.trial,
            d.step,
            v.cycles,
            d.field,
            d.recorded,
            d.recomputed
        ),
    }
}

/// Republishes a recording under a new run id, on the embedded router, at `--speed`.
fn republish(args: &ReplayArgs) -> Result<()> {
    let bytes =
        std::fs::read(&args.file).with_context(|| format!("reading {}", args.file.display()))?;
    let run = args
        .run_id
        .clone()
        .unwrap_or_else(crate::launch::fresh_run_id);
    keys::check_run_id(&run)?;
    let (session, endpoint) = lida_node::launcher::open_router(args.listen.as_deref())?;
    let alive = keys::alive(&run, "replay");
    let _token = session
        .liveliness()
        .declare_token(&alive)
        .wait()
        .map_err(|e| anyhow!("token {alive}: {e}"))?;
    eprintln!(
        "replaying {} as run {run} on {endpoint}",
        args.file.display()
    );
    std::thread::sleep(Duration::from_millis(args.delay_ms));
    let start = std::time::Instant::now();
    let mut first_time = None;
    let mut published = 0u64;
    for message in
        mcap::MessageStream::new(&bytes).map_err(|e| anyhow!("{}: {e}", args.file.display()))?
    {
        let m = message.map_err(|e| anyhow!("{}: {e}", args.file.display()))?;
        let Some((old_run, component, port)) = keys::parse(&m.channel.topic) else {
            continue;
        };
        let t0 = *first_time.get_or_insert(m.log_time);
        if args.speed > 0.0 {
            let due = Duration::from_secs_f64((m.log_time - t0) as f64 * 1e-9 / args.speed);
            if let Some(wait) = due.checked_sub(start.elapsed()) {
                std::thread::sleep(wait);
            }
        }
        let payload = String::from_utf8_lossy(&m.data).replace(
            &format!("\"run_id\":\"{old_run}\""),
            &format!("\"run_id\":\"{run}\""),
        );
        session
            .put(keys::data(&run, component, port), payload)
            .wait()
            .map_err(|e| anyhow!("publish: {e}"))?;
        published += 1;
    }
    eprintln!("replayed {published} messages");
    Ok(())
}
