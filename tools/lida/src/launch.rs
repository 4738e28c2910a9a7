//! `lida launch`: the whole graph as child processes over Zenoh, lockstep, from the configs.

use crate::run::{RunArgs, print_report};
use crate::trace::TraceWriter;
use anyhow::{Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use lida_core::{RunId, SmsCycle, Stamped};
use lida_node::environment::TrialEnd;
use lida_node::launcher::{LaunchObserver, LaunchOptions, Launched, launch};
use lida_node::placement::Placement;
use lida_runtime::{Observer, Protocol};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Arguments of `lida launch`.
#[derive(Args, Debug)]
pub struct LaunchArgs {
    #[command(flatten)]
    run: RunArgs,
    /// Placement file: which components share a process, on which host (default: one local
    /// process per component).
    #[arg(long)]
    placement: Option<PathBuf>,
    /// Where the embedded Zenoh router listens (default tcp/127.0.0.1:7447, or a free port if
    /// that one is taken; port 0: any free port).
    #[arg(long)]
    listen: Option<String>,
    /// Use this existing Zenoh router (e.g. `zenohd` for runs across machines) instead of the
    /// embedded one; every node connects to it.
    #[arg(long, conflicts_with = "listen")]
    connect: Option<String>,
    /// Run id (default: a fresh one).
    #[arg(long)]
    run_id: Option<String>,
    /// Run every local node on these CPUs (e.g. `0` or `0,1`); default: every CPU, or all but
    /// the recorder's when recording with `recorder_core = "own"`. Nodes on a single CPU poll
    /// for 20 µs unless the placement sets `spin_us`.
    #[arg(long, value_delimiter = ',')]
    node_cpus: Option<Vec<usize>>,
    /// Free-run at this real-time factor instead of lockstep (1.0: real time): the environment
    /// advances on its own clock and a command applies when it arrives.
    #[arg(long)]
    free_run: Option<f64>,
    /// A Zenoh JSON5 config for the launcher's session and every child's (credentials, TLS),
    /// e.g. a copy of examples/zenoh/lida-client.json5; with `--connect` only. Every session
    /// is then a client of the router. docs/distributed.md.
    #[arg(long, requires = "connect")]
    zenoh_config: Option<PathBuf>,
    /// Seconds a host may stay unreachable: a shorter partition pauses the run, which goes on
    /// when the link returns; a longer one stops it, naming the unreachable components (with
    /// --restart, the run waits up to --ready-timeout for them to start again). Every
    /// session announces it as its link lease (the router's own lease must be at least this).
    #[arg(long, default_value_t = 30.0, value_parser = parse_seconds)]
    peer_timeout: f64,
    /// Seconds the components may take to come up, at the start and after a restart: a
    /// restart-enabled run whose hosts were apart waits this long for the nodes of the other
    /// hosts to be started again.
    #[arg(long, default_value_t = 30.0, value_parser = parse_seconds)]
    ready_timeout: f64,
    /// Seconds a lockstep run may make no cycle progress before it stops, naming which
    /// components have not published which port for which stamp (0: never).
    #[arg(long, default_value_t = 10.0, value_parser = parse_seconds_or_zero)]
    stall_timeout: f64,
    /// Restart a component that dies: every node starts again and the run goes on from the
    /// start of the trial it interrupted, with every module's state as it was there (the
    /// result does not change). Checkpoints go to --state-dir (default
    /// out/runs/<run>/state).
    #[arg(long, conflicts_with = "free_run")]
    restart: bool,
    /// With --restart: after this many restarts of one component, its next death stops the
    /// run.
    #[arg(long, default_value_t = 3, requires = "restart")]
    max_restarts: u32,
}

/// A positive, finite number of seconds.
pub(crate) fn parse_seconds(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(s) if s.is_finite() && s > 0.0 => Ok(s),
        _ => Err(format!("`{text}` is not a positive number of seconds")),
    }
}

/// A finite number of seconds, at least 0.
pub(crate) fn parse_seconds_or_zero(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(s) if s.is_finite() && s >= 0.0 => Ok(s),
        _ => Err(format!("`{text}` is not a number of seconds (0 or more)")),
    }
}

struct Follow {
    trace: Option<TraceWriter>,
    progress: ProgressBar,
    clock: CycleClock,
    /// Steps per trial (to show a rewind).
    steps: u32,
}

/// When a launched run's first and last cycles ended, and how many there were: its cycle rate.
#[derive(Default)]
pub struct CycleClock {
    first: Option<Instant>,
    last: Option<Instant>,
    cycles: u64,
}

impl CycleClock {
    /// A cycle ended now.
    pub fn tick(&mut self) {
        let now = Instant::now();
        self.first.get_or_insert(now);
        self.last = Some(now);
        self.cycles += 1;
    }

    /// When the first cycle ended.
    pub fn first(&self) -> Option<Instant> {
        self.first
    }

    /// Seconds per cycle, from the first cycle's end to the last's (`None` before two cycles).
    pub fn seconds_per_cycle(&self) -> Option<f64> {
        let intervals = self.cycles.checked_sub(1).filter(|&n| n > 0)?;
        Some((self.last? - self.first?).as_secs_f64() / intervals as f64)
    }

    /// "N cycles in S s (R cycles/s)".
    fn rate(&self) -> Option<String> {
        let per_cycle = self.seconds_per_cycle()?;
        Some(format!(
            "{} cycles in {:.2} s ({:.0} cycles/s)",
            self.cycles,
            per_cycle * (self.cycles - 1) as f64,
            1.0 / per_cycle
        ))
    }
}

impl LaunchObserver for Follow {
    fn on_ready(&mut self, endpoint: &str, startup: Duration) {
        eprintln!(
            "all components up in {:.0} ms; router at {endpoint}",
            startup.as_secs_f64() * 1e3
        );
    }

    fn on_sms(&mut self, cycle: &Stamped<SmsCycle>) {
        if let (Some(trace), Some(event)) = (self.trace.as_mut(), &cycle.body.reward) {
            trace.on_reward(&cycle.stamp, event);
        }
        self.progress.inc(1);
        self.clock.tick();
    }

    fn on_trial(&mut self, end: &TrialEnd) {
        self.progress
            .set_message(format!("trial {} done", end.stamp.trial));
    }

    fn on_param_change(&mut self, change: &lida_runtime::ParamChange) {
        self.progress.println(format!(
            "{} from trial {} step {}",
            change.describe(),
            change.trial,
            change.step
        ));
        if let Some(trace) = self.trace.as_mut() {
            trace.on_param_change(change);
        }
    }

    fn trace_len(&mut self) -> Option<u64> {
        let trace = self.trace.as_mut()?;
        match trace.len() {
            Ok(len) => Some(len),
            Err(e) => {
                tracing::error!("{e:#}");
                None
            }
        }
    }

    fn rewind(&mut self, trial: u32, trace_len: Option<u64>) {
        eprintln!("rewinding to the start of trial {trial} (trials count from 0)");
        if let Some(trace) = self.trace.as_mut()
            && let Err(e) = trace.truncate(trace_len.unwrap_or(0))
        {
            tracing::error!("{e:#}");
        }
        self.progress
            .set_position(u64::from(trial) * (u64::from(self.steps) + 1));
    }
}

/// A run id that no other run on this machine uses.
pub fn fresh_run_id() -> String {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    format!("r{}-{nanos:x}", std::process::id())
}

/// Runs `lida launch`.
pub fn run(mut args: LaunchArgs) -> Result<()> {
    let resume = match args.run.resume.clone() {
        Some(dir) => {
            let (_, manifest, checkpoint) = crate::state::open(&dir)?;
            manifest.apply(&mut args.run);
            args.run.state_dir = Some(dir);
            eprintln!(
                "resuming run {} at trial {} ({} trials, counted from 0)",
                manifest.run_id,
                checkpoint.trial(),
                manifest.trials
            );
            Some(checkpoint)
        }
        None => None,
    };
    // Validate before starting anything, so bad configs exit 2 from here. `configs` holds the
    // built-in files the nodes read until the run is over.
    let configs = crate::defaults::Configs::default();
    let files = (
        configs.resolve(&args.run.agent)?,
        configs.resolve(&args.run.world)?,
    );
    let (agent, world) = configs.load_pair(&files.0, &files.1)?;
    let graph = lida_config::graph_or_default(args.run.graph.as_deref())?;
    lida_config::validate_agent_graph(&agent, &graph.config)?;
    lida_runtime::registry::check_params(&agent, &world.config, &graph)?;
    let placement = match &args.placement {
        Some(p) => Placement::load(p, &graph.config)?,
        None => Placement::one_per_component(&graph.config),
    };
    if let Some(cpus) = &args.node_cpus {
        let allowed = lida_node::launcher::allowed_cpus();
        if let Some(cpu) = cpus.iter().find(|c| !allowed.contains(c)) {
            let allowed: Vec<String> = allowed.iter().map(usize::to_string).collect();
            return Err(lida_node::placement::PlacementError {
                file: "--node-cpus".into(),
                message: format!(
                    "CPU {cpu} is not one this process may run on (allowed: {})",
                    allowed.join(",")
                ),
            }
            .into());
        }
    }
    let run_id = args.run_id.clone().unwrap_or_else(fresh_run_id);
    let mut options = options(&args.run, files, &run_id, graph, placement)?;
    options.protocol.free_run = args.free_run;
    options.listen.clone_from(&args.listen);
    options.connect.clone_from(&args.connect);
    options.node_cpus.clone_from(&args.node_cpus);
    options.zenoh_config = args
        .zenoh_config
        .as_ref()
        .map(|p| std::path::absolute(p).unwrap_or(p.clone()));
    options.peer_timeout = Duration::from_secs_f64(args.peer_timeout);
    // A viewer that waits for its client may take as long as the user does.
    if !(args.run.view && args.run.serve.view_wait) {
        options.ready_timeout = Duration::from_secs_f64(args.ready_timeout);
    }
    options.stall_timeout = Duration::from_secs_f64(args.stall_timeout);
    options.restart = restart_options(&args, &run_id, resume)?;
    follow_launch(&options, &args.run, &agent.config.name, &world.config)
}

/// The checkpoints of a launch: restarts if asked, the state directory (given, or by
/// default for a restarting run; a new one gets the run's manifest), the checkpoint resumed.
fn restart_options(
    args: &LaunchArgs,
    run_id: &str,
    resume: Option<lida_runtime::RunCheckpoint>,
) -> Result<lida_node::launcher::RestartOptions> {
    let state_dir = args.run.state_dir.clone().or_else(|| {
        args.restart
            .then(|| PathBuf::from("out/runs").join(run_id).join("state"))
    });
    if let (Some(dir), None) = (&state_dir, &resume) {
        crate::state::create(dir, &crate::state::Manifest::of(&args.run, run_id))?;
    }
    Ok(lida_node::launcher::RestartOptions {
        restart: args.restart,
        max_restarts: args.max_restarts,
        state_dir,
        resume,
    })
}

/// `lida run` of a graph with external components: the built-in components run in this
/// process, as nodes around an embedded router on a free loopback port; the externals are
/// started and supervised as `lida launch` does.
pub fn run_in_process_with_externals(
    args: &RunArgs,
    configs: &crate::defaults::Configs,
    agent: &lida_config::Loaded<lida_core::config::AgentConfig>,
    world: &lida_core::config::WorldConfig,
    graph: lida_config::Loaded<lida_graph::Graph>,
) -> Result<()> {
    let placement = Placement::single_process(&graph.config);
    let run_id = fresh_run_id();
    let files = (configs.resolve(&args.agent)?, configs.resolve(&args.world)?);
    let mut options = options(args, files, &run_id, graph, placement)?;
    options.in_process = true;
    options.listen = Some(lida_transport::session::free_loopback_endpoint()?);
    follow_launch(&options, args, &agent.config.name, world)
}

/// The launch of `args`' run as `run_id`, from the resolved (agent, world) `files`, with
/// `graph` placed as `placement`; the rest as `lida launch` defaults.
fn options(
    args: &RunArgs,
    (agent, world): (std::path::PathBuf, std::path::PathBuf),
    run_id: &str,
    graph: lida_config::Loaded<lida_graph::Graph>,
    placement: Placement,
) -> Result<LaunchOptions> {
    // The children load the same file; without one they use the same built-in default.
    let graph_file = args
        .graph
        .as_ref()
        .map(|p| std::path::absolute(p).unwrap_or(p.clone()));
    let codelets = graph.config.competitors();
    Ok(LaunchOptions {
        agent: std::path::absolute(&agent).unwrap_or(agent.clone()),
        world: std::path::absolute(&world).unwrap_or(world.clone()),
        graph: Arc::new(graph.config),
        graph_file,
        placement,
        protocol: Protocol {
            run_id: RunId::new(run_id),
            seed: args.seed,
            trials: args.trials,
            steps: args.steps,
            codelets,
            ..Protocol::default()
        },
        listen: None,
        connect: None,
        exe: std::env::current_exe().context("locating the lida executable")?,
        record: args
            .record
            .as_ref()
            .map(|p| std::path::absolute(p).unwrap_or(p.clone())),
        view: args.view.then(|| args.serve.to_args()),
        // A viewer that waits for its client may take as long as the user does.
        ready_timeout: Duration::from_secs(if args.view && args.serve.view_wait {
            24 * 3600
        } else {
            30
        }),
        stall_timeout: lida_node::launcher::DEFAULT_STALL_TIMEOUT,
        node_cpus: None,
        in_process: false,
        zenoh_config: None,
        peer_timeout: lida_node::launcher::DEFAULT_PEER_TIMEOUT,
        restart: Default::default(),
        metrics: lida_node::launcher::MetricsOptions {
            on: true,
            serve: args.metrics.clone(),
        },
    })
}

/// Launches, follows the run with a progress bar (and the trace), and prints its report.
fn follow_launch(
    options: &LaunchOptions,
    args: &RunArgs,
    agent_name: &str,
    world: &lida_core::config::WorldConfig,
) -> Result<()> {
    let run_id = options.protocol.run_id.to_string();
    let interrupted = Arc::new(AtomicBool::new(false));
    let flag = interrupted.clone();
    ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed))
        .context("installing the Ctrl-C handler")?;
    let cycles = u64::from(args.trials) * (u64::from(args.steps) + 1);
    let progress = ProgressBar::new(cycles).with_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} cycles {msg}",
        )
        .context("progress bar template")?,
    );
    let resumed = options.restart.resume.as_ref();
    let codelets = !options.protocol.codelets.is_empty();
    let trace = crate::run::open_trace(args, world, resumed, codelets)?;
    if let Some(c) = resumed {
        progress.set_position(u64::from(c.trial()) * (u64::from(args.steps) + 1));
    }
    let mut follow = Follow {
        trace,
        progress,
        clock: CycleClock::default(),
        steps: args.steps,
    };
    eprintln!("run {run_id}");
    let launched =
        launch(options, &mut follow, &interrupted).with_context(|| format!("run {run_id}"))?;
    let report = &launched.report;
    follow.progress.finish_and_clear();
    if let Some(rate) = follow.clock.rate() {
        eprintln!("{rate}");
    }
    if let Some(trace) = follow.trace.take() {
        trace.finish()?;
    }
    let protocol = &options.protocol;
    if launched.strangers > 0 {
        tracing::info!(
            "ignored {} liveliness token(s) under lida/{run_id}/alive/ that are not the run's",
            launched.strangers
        );
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(report)?);
    } else {
        print_report(agent_name, protocol, report);
        if protocol.free_run.is_some() {
            println!("free-run: cycles processed and steps missed per component");
            for s in &launched.stats {
                println!(
                    "  {:<18} {:>8} processed {:>8} missed",
                    s.component, s.processed, s.missed
                );
            }
        }
    }
    let done = resumed.map_or(0, |c| u64::from(c.trial()) * (u64::from(args.steps) + 1));
    recording_outcome(options, &launched, cycles - done)
        .with_context(|| format!("run {run_id}: the run itself finished; its report is above"))
}

/// Whether a launch's recording (if it recorded) is whole: its recorder neither died during
/// the run nor had to be stopped after it, and the file holds each of the `cycles` the run
/// went through once.
fn recording_outcome(options: &LaunchOptions, launched: &Launched, cycles: u64) -> Result<()> {
    let Some(file) = &options.record else {
        return Ok(());
    };
    if launched.recording_lost {
        anyhow::bail!(
            "the recorder died during the run: {} misses the rest of it",
            file.display()
        );
    }
    if let Some(why) = &launched.recording_unfinished {
        anyhow::bail!("the recorder did not finish {}: {why}", file.display());
    }
    check_recording(file, cycles)
}

/// A launched recording holds every cycle the run went through once: its summary is written
/// and its sensory frames number `cycles` (a rewound part is in it once). Otherwise an error
/// saying how much is missing.
fn check_recording(file: &std::path::Path, cycles: u64) -> Result<()> {
    let inspection = lida_record::inspect(file).map_err(|e| anyhow::anyhow!(e))?;
    let frame = format!("/{}", lida_graph::ports::ENVIRONMENT_FRAME.name);
    let frames: u64 = inspection
        .channels
        .iter()
        .filter(|c| c.topic.ends_with(&frame))
        .map(|c| c.messages)
        .sum();
    let unfinished = match inspection.has_summary {
        true => "",
        false => " and has no summary (the recorder did not finish it)",
    };
    if frames != cycles || !inspection.has_summary {
        anyhow::bail!(
            "the recording {} is incomplete: it holds {frames} of the run's {cycles} cycles' \
             sensory frames{unfinished}",
            file.display()
        );
    }
    Ok(())
}
