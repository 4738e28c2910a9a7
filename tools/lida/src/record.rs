//! Recording: the run info every recording carries, `lida inspect`, and `lida record` (a live
//! run's bus, to MCAP).

use crate::priority::{Priority, PriorityControl};
use crate::shm_sources::{ShmFrames, ShmPorts};
use anyhow::{Context, Result, anyhow};
use clap::Args;
use lida_config::Loaded;
use lida_core::config::{AgentConfig, WorldConfig};
use lida_graph::{Graph, PortRef, ports};
use lida_node::frames::substep_message;
use lida_node::launcher::DEFAULT_ENDPOINT;
use lida_record::{LiveRecorder, Recorder, Route, Routes, RunInfo, SourceError};
use lida_runtime::Protocol;
use lida_transport::frames::RawFrame;
use lida_transport::{SessionOptions, keys};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;
use zenoh::Wait;

/// What a recording says about its run, whose component graph is `graph`.
pub fn run_info(
    protocol: &Protocol,
    agent: &Loaded<AgentConfig>,
    world: &Loaded<WorldConfig>,
    graph: &Graph,
    placement: &str,
) -> RunInfo {
    RunInfo {
        run_id: protocol.run_id.to_string(),
        seed: protocol.seed,
        agent_config: toml::to_string(&agent.config).unwrap_or_default(),
        world_config: toml::to_string(&world.config).unwrap_or_default(),
        git_revision: crate::revision::git_revision(),
        placement: placement.to_owned(),
        graph: Some(Arc::new(graph.clone())),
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
    /// Also draw one trial top down into this PNG: the arena, each box's path from its start
    /// (outline) to its end (filled) and the robot's (grey disc to black disc).
    #[arg(long, value_name = "PNG")]
    plot: Option<PathBuf>,
    /// The trial `--plot` draws (from 0, as in stamps; default: the last recorded).
    #[arg(long, requires = "plot")]
    trial: Option<u32>,
}

/// Draws one trial of the recording `file` into `png` (`lida inspect --plot`).
fn plot_trial(file: &Path, png: &Path, trial: Option<u32>) -> Result<()> {
    let paths = lida_record::read_paths(file).map_err(|e| anyhow!(e))?;
    let chosen = match trial {
        Some(t) => paths.trial(t).ok_or_else(|| {
            let there: Vec<String> = paths.trials.iter().map(|t| t.trial.to_string()).collect();
            anyhow!(
                "{}: no frames of trial {t} (trials recorded: {})",
                file.display(),
                there.join(", ")
            )
        })?,
        None => paths
            .trials
            .last()
            .ok_or_else(|| anyhow!("{}: no trial recorded", file.display()))?,
    };
    let title = format!(
        "run {}, trial {} ({} cycles)",
        paths.run_id,
        chosen.trial,
        chosen.robot.len()
    );
    let picture = lida_report::arena::ArenaPicture {
        world: &paths.world,
        robot: &chosen.robot,
        boxes: &chosen.boxes,
        title: &title,
    };
    lida_report::arena::draw_arena(png, &picture)?;
    eprintln!("drew trial {} into {}", chosen.trial, png.display());
    Ok(())
}

/// Runs `lida inspect`.
pub fn inspect(args: InspectArgs) -> Result<()> {
    crate::input::check_mcap(&args.file)?;
    let report = lida_record::inspect(&args.file).map_err(|e| anyhow!(e))?;
    if let Some(png) = &args.plot {
        plot_trial(&args.file, png, args.trial)?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    let unfinished = match &report.cut {
        _ if report.has_summary => String::new(),
        Some(cut) => format!(" (no summary: the recorder did not finish; {cut})"),
        None => " (no summary: the recorder did not finish)".to_owned(),
    };
    println!(
        "{}: {} messages on {} channels{unfinished}",
        args.file.display(),
        report.messages,
        report.channels.len(),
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
    print_metrics(&report.metrics);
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

/// The summary of the recording's `/lida/metrics` channel, if it has one.
fn print_metrics(metrics: &[lida_record::MetricsSummary]) {
    if metrics.is_empty() {
        return;
    }
    let us = |s: Option<f64>| s.map_or("-".to_owned(), |s| format!("{:.0}", s * 1e6));
    println!(
        "{} ({} samples):\n{:<20} {:>8} {:>12} {:>12} {:>12} {:>12} {:>6} {:>8} {:>6} {:>8}",
        lida_metrics::METRICS_TOPIC,
        metrics.iter().map(|m| m.samples).sum::<u64>(),
        "component",
        "cycles",
        "proc p50 µs",
        "proc p99 µs",
        "wait p50 µs",
        "wait p99 µs",
        "late",
        "dropped",
        "queue",
        "RSS MiB"
    );
    for m in metrics {
        println!(
            "{:<20} {:>8} {:>12} {:>12} {:>12} {:>12} {:>6} {:>8} {:>6} {:>8}",
            m.component,
            m.cycles,
            us(m.processing_p50_s),
            us(m.processing_p99_s),
            us(m.wait_p50_s),
            us(m.wait_p99_s),
            m.late,
            m.dropped,
            m.max_queue_depth,
            m.max_rss_bytes
                .map_or("-".to_owned(), |b| format!("{:.1}", b as f64 / 1048576.0)),
        );
    }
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
    /// How the recorder shares the CPU with the run: `normal` (the default) as any process;
    /// `background` takes only CPU time nothing else wants while it keeps up, and nice 19
    /// while it catches up; `low` is nice 19 throughout. The run's publishers wait for a
    /// recorder that falls behind rather than drop messages, so under a load that never idles
    /// `background` and `low` slow the run to the little CPU they get.
    #[arg(long, value_enum, default_value_t = Priority::Normal)]
    priority: Priority,
    /// A Zenoh JSON5 config to start from: credentials (the recorder then joins as a client
    /// of the router), TLS. `lida launch --zenoh-config` passes its own. docs/distributed.md.
    #[arg(long)]
    zenoh_config: Option<PathBuf>,
    /// Hold back the messages of the two newest trials, so that a rewind of the run (`lida
    /// launch --restart`, marked on `control/rewind`) drops the part rewound: the recording
    /// then holds every cycle once. `lida launch --restart --record` passes it. Costs two
    /// trials of messages in memory; they are written when the recording finishes.
    #[arg(long)]
    hold_trials: bool,
    /// Declare the recorder's liveliness token once subscribed: the launcher that started
    /// this recorder (`lida launch --record` passes it) waits for it before the run starts, and
    /// its death is then the run's error. A recorder started by hand declares none: it may
    /// come and go without touching the run.
    #[arg(long, hide = true)]
    announce: bool,
}

/// Runs `lida record` until Ctrl-C (or until the run's environment publishes its report).
pub fn record(args: RecordArgs) -> Result<()> {
    // Before any thread starts, so that every thread of the recorder inherits it.
    let mut priority = PriorityControl::start(args.priority);
    // A peer: declarations and tokens reach each node over one direct link, in order, so a
    // node that has seen the recorder's token also knows its subscription.
    // With credentials, a client: a peer would take gossiped links it cannot authenticate.
    let mut options = match args.zenoh_config {
        Some(_) => SessionOptions::client(args.connect.clone()),
        None => SessionOptions::peer(args.connect.clone()),
    };
    options.config_file.clone_from(&args.zenoh_config);
    let session = lida_transport::open(&options)
        .with_context(|| format!("connecting to {:?}", args.connect))?;
    let graph = Arc::new(lida_config::graph_or_default(args.graph.as_deref())?.config);
    let mut recorder = Recorder::create(&args.output, &live_info(&args, graph.clone())?)?;
    if args.hold_trials {
        recorder = recorder.hold_trials();
    }
    let shm_ports = parse_ports(&graph, &args.shm_ports)?;
    let zenoh_keys = if shm_ports.is_empty() && !args.shm_frames {
        vec![keys::run_all(&args.run_id)]
    } else {
        keys_not_on_shm(recorder.routes(), &shm_ports, args.shm_frames)
    };
    let (tx, bus) = std::sync::mpsc::channel::<(String, Vec<u8>)>();
    let _subscribers = subscribe(&session, &zenoh_keys, tx)?;
    let mut live = live_sources(LiveRecorder::new(recorder, bus), &args, &shm_ports)?;
    if args.announce {
        // The launcher that started this recorder waits for each rewind's acknowledgement.
        let (ack_session, run) = (session.clone(), args.run_id.clone());
        live = live.with_rewind_ack(Box::new(move |trial| {
            let key = lida_node::node::control_key(&run, lida_graph::graph::REWOUND);
            if let Err(e) = ack_session
                .put(key, format!("{{\"trial\":{trial}}}"))
                .wait()
            {
                tracing::warn!("acknowledging the rewind to trial {trial}: {e}");
            }
        }));
    }
    // Announce only once subscribed: a launcher waits for this token before starting the run.
    let alive = keys::alive(&args.run_id, lida_node::launcher::RECORDER);
    let _token = match args.announce {
        true => Some(
            session
                .liveliness()
                .declare_token(&alive)
                .wait()
                .map_err(|e| anyhow!("token {alive}: {e}"))?,
        ),
        false => None,
    };
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed))
        .context("installing the Ctrl-C handler")?;
    eprintln!(
        "recording {} to {} (Ctrl-C to stop)",
        keys::run_all(&args.run_id),
        args.output.display()
    );
    let n = live.run(&stop, &mut |n| priority.drained(n))?;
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

/// What a live recording says about its run: the arguments, and the configs if given.
fn live_info(args: &RecordArgs, graph: Arc<Graph>) -> Result<RunInfo> {
    let mut info = RunInfo {
        run_id: args.run_id.clone(),
        seed: args.seed,
        placement: "distributed (lida record)".into(),
        git_revision: crate::revision::git_revision(),
        graph: Some(graph),
        ..RunInfo::default()
    };
    if let (Some(agent), Some(world)) = (&args.agent, &args.world) {
        let (agent, world) = lida_config::load_pair(agent, world)?;
        info.agent_config = toml::to_string(&agent.config).unwrap_or_default();
        info.world_config = toml::to_string(&world.config).unwrap_or_default();
    }
    Ok(info)
}

/// Subscribes to `keys`, each sample going to `tx` as `(key, payload)`.
fn subscribe(
    session: &zenoh::Session,
    keys: &[String],
    tx: std::sync::mpsc::Sender<(String, Vec<u8>)>,
) -> Result<Vec<zenoh::pubsub::Subscriber<()>>> {
    keys.iter()
        .map(|key| {
            let tx = tx.clone();
            session
                .declare_subscriber(key)
                .callback(move |s| {
                    let _ = tx.send((
                        s.key_expr().as_str().to_owned(),
                        s.payload().to_bytes().into_owned(),
                    ));
                })
                .wait()
                .map_err(|e| anyhow!("subscribe {key}: {e}"))
        })
        .collect()
}

/// The live recorder's sources besides its subscription: the ports and the frames over the
/// run's iceoryx2 shared memory, and the raw substep frames over Zenoh.
fn live_sources(
    live: LiveRecorder,
    args: &RecordArgs,
    shm_ports: &[PortRef],
) -> Result<LiveRecorder> {
    let run_id = lida_core::RunId::new(args.run_id.clone());
    let raw_run = run_id.clone();
    let mut live = live.with_raw_substeps(Box::new(move |payload| {
        RawFrame::from_bytes(payload)
            .map(|raw| substep_message(&raw, &raw_run))
            .map_err(|e| SourceError(e.to_string()))
    }));
    if !shm_ports.is_empty() {
        let names: Vec<(&str, &str)> = shm_ports
            .iter()
            .map(|p| (p.component.as_str(), p.port.as_str()))
            .collect();
        let inbox = lida_transport::ports::ShmInbox::open_polling(&args.run_id, &names)
            .map_err(|e| anyhow!("ports over iceoryx2: {e}"))?;
        live = live.with_ports(Box::new(ShmPorts(inbox)), shm_ports);
    }
    if args.shm_frames {
        let frames = lida_transport::frames::FrameSubscriber::open_polling(&args.run_id)
            .map_err(|e| anyhow!("substep frames over iceoryx2: {e}"))?;
        live = live.with_frames(Box::new(ShmFrames::new(frames, run_id)));
    }
    Ok(live)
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
fn keys_not_on_shm(routes: &Routes, shm: &[PortRef], frames: bool) -> Vec<String> {
    let graph = routes.graph();
    let mut keys: Vec<String> = graph
        .instances
        .iter()
        .flat_map(|i| {
            i.outputs.iter().map(|o| PortRef {
                component: i.name.clone(),
                port: o.port.clone(),
            })
        })
        .filter(|port| !shm.contains(port))
        .map(|p| routes.key(&p.component, &p.port))
        .filter(|key| match routes.route(key) {
            // Subscribed to below, whatever the frames' transport.
            Route::Substeps => false,
            Route::Frame => !frames,
            _ => true,
        })
        .collect();
    if !frames {
        keys.push(routes.environment_key(&ports::ENVIRONMENT_SUBSTEPS));
    }
    keys.push(routes.key("*", ports::STATS_PORT));
    keys.push(routes.key("*", lida_metrics::METRICS_PORT)); // metrics
    // The SMS's live learning-rate switches: requests, and the stamps they took effect at
    // (`**` matches the request key itself too).
    let sms = graph.learner_name();
    keys.push(routes.key(sms, &format!("{}/**", ports::SWITCH_PORT)));
    // Every instance's live parameters: requests, changes made (with their stamps), refusals.
    keys.push(routes.key("*", &format!("{}/**", ports::PARAM_PORT)));
    // A restarted run's rewinds (`lida launch --restart`), and the start (a free-run's
    // recording is marked as such).
    keys.push(routes.key(lida_graph::graph::CONTROL, lida_graph::graph::REWIND));
    keys.push(routes.key(lida_graph::graph::CONTROL, "start"));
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
    /// Serve the recording's Foxglove channels live to Foxglove (at --speed) instead of
    /// republishing it on Zenoh.
    #[arg(long, conflicts_with = "verify")]
    view: bool,
    #[command(flatten)]
    serve: crate::view::ServeArgs,
}

/// Runs `lida replay`.
pub fn replay(args: ReplayArgs) -> Result<()> {
    crate::input::check_mcap(&args.file)?;
    if args.view {
        return crate::view::replay(&args.file, args.speed, &args.serve);
    }
    if !args.verify {
        return republish(&args);
    }
    let v = lida_record::verify(&args.file).map_err(|e| anyhow!(e))?;
    match v.divergence {
        None => {
            let mut switches = match v.live_switches {
                0 => String::new(),
                n => format!(" (with the {n} live learning-rate switch(es) it records)"),
            };
            if v.param_changes > 0 {
                switches += &format!(
                    " (with the {} live parameter change(s) it records, made again where                      they took effect)",
                    v.param_changes
                );
            }
            println!(
                "verified {} cycles: every motor command and reward update equals the \
                 recording{switches}",
                v.cycles
            );
            if !v.rewinds.is_empty() {
                let trials: Vec<String> = v.rewinds.iter().map(|t| t.to_string()).collect();
                println!(
                    "the run restarted {} time(s), rewinding to the start of trial {} (trials \
                     count from 0): each rewound cycle is verified once",
                    v.rewinds.len(),
                    trials.join(", ")
                );
            }
            if let (Some(cut), Some((trial, step))) = (v.cut, v.last) {
                println!(
                    "the recording is unfinished ({cut}): verified up to trial {trial} step \
                     {step}, its last whole cycle"
                );
            }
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
