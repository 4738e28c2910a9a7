//! `lida run`: one agent, one world, the paper's protocol, in one process.

use crate::defaults;
use crate::trace::TraceWriter;
use anyhow::{Context, Result};
use clap::Args;
use lida_core::RunId;
use lida_runtime::{
    CheckpointError, CheckpointHook, PendingCheckpoint, Protocol, RunCheckpoint, RunControl,
    RunReport, run_graph_in_process,
};

/// What `lida run` observes a run with: its trace, its recorder and its viewer, each if asked
/// for.
type Observed<'a> = (
    &'a mut Option<TraceWriter>,
    (
        &'a mut Option<crate::watch::Recorder>,
        &'a mut Option<crate::watch::Viewer>,
    ),
);
use std::path::PathBuf;

/// The arguments `lida run` and `lida launch` share: what to run, and how long.
#[derive(Args, Debug)]
pub struct RunArgs {
    /// Agent config (TOML). The shipped ones (`agent_configs/*.toml`) are built in: used when
    /// the working directory has no such file.
    #[arg(long, default_value_os_t = defaults::condition("dynamic"))]
    pub agent: PathBuf,
    /// World config (TOML); `world_configs/paper_arena.toml` is built in, like the agents.
    #[arg(long, default_value_os_t = defaults::world())]
    pub world: PathBuf,
    /// Component graph (TOML; default: the paper's nine components,
    /// agent_configs/graphs/lida_cycle.toml, built in).
    #[arg(long)]
    pub graph: Option<PathBuf>,
    /// Seed of every random stream.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Consecutive trials (the world is reset at each; memories are kept).
    #[arg(long, default_value_t = 10)]
    pub trials: u32,
    /// Steps per trial.
    #[arg(long, default_value_t = 500)]
    pub steps: u32,
    /// Write every reward update as a JSON line to this file.
    #[arg(long)]
    pub trace: Option<PathBuf>,
    /// Print the report as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Record the run to this MCAP file (every message of every cycle, the configs, the seed).
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// Keep the run's arguments and, at the start of every trial, its checkpoint (every
    /// module's lasting state, the accounting, the trace's length) in this directory.
    #[arg(long)]
    pub state_dir: Option<PathBuf>,
    /// Go on with the run whose state directory this is, from its last complete trial (its
    /// arguments are the directory's; the trace is cut back to that trial and continued).
    #[arg(long, conflicts_with_all = ["state_dir", "record"])]
    pub resume: Option<PathBuf>,
    /// Serve per-component metrics in the Prometheus text format at http://ADDR/metrics
    /// (`HOST:PORT`, e.g. 127.0.0.1:9464; port 0 picks a free one, printed on standard error).
    #[arg(long, value_name = "ADDR")]
    pub metrics: Option<String>,
    /// Serve the run live to Foxglove (connect Foxglove to ws://localhost:8765; --port,
    /// --view-wait). Watching changes nothing of the run: a slow viewer misses messages.
    #[arg(long)]
    pub view: bool,
    #[command(flatten)]
    pub serve: crate::watch::ServeArgs,
}

/// A run to resume: its state directory, run id and newest checkpoint.
type Resumed = (lida_runtime::StateDir, String, RunCheckpoint);

/// `--resume DIR`: the run's arguments put into `args`, and what to go on from.
fn resumed(args: &mut RunArgs) -> Result<Option<Resumed>> {
    let Some(dir) = args.resume.clone() else {
        return Ok(None);
    };
    let (state, manifest, checkpoint) = crate::state::open(&dir)?;
    manifest.apply(args);
    eprintln!(
        "resuming run {} at trial {} ({} trials, counted from 0)",
        manifest.run_id,
        checkpoint.trial(),
        manifest.trials
    );
    Ok(Some((state, manifest.run_id, checkpoint)))
}

/// The protocol of `args`' run `run_id` of `graph` (whose competing codelets it counts).
fn protocol_of(args: &RunArgs, run_id: &str, graph: &lida_graph::Graph) -> Protocol {
    Protocol {
        run_id: RunId::new(run_id),
        seed: args.seed,
        trials: args.trials,
        steps: args.steps,
        codelets: graph.competitors(),
        ..Protocol::default()
    }
}

/// The run's trace: a new file, or the resumed one cut back to its checkpoint's length.
pub(crate) fn open_trace(
    args: &RunArgs,
    world: &lida_core::config::WorldConfig,
    resume: Option<&RunCheckpoint>,
    codelets: bool,
) -> Result<Option<TraceWriter>> {
    let trace = match (&args.trace, resume) {
        (Some(path), Some(c)) => Some(TraceWriter::resume(
            path,
            world,
            args.seed,
            c.trace_len.unwrap_or(0),
        )?),
        (Some(path), None) => Some(TraceWriter::create(path, world, args.seed)?),
        (None, _) => None,
    };
    Ok(trace.map(|t| t.with_codelets(codelets)))
}

/// Runs `lida run`.
pub fn run(mut args: RunArgs) -> Result<()> {
    let resume = resumed(&mut args)?;
    let configs = defaults::Configs::default();
    let (agent, world) = configs.load_pair(&args.agent, &args.world)?;
    let graph = lida_config::graph_or_default(args.graph.as_deref())?;
    lida_config::validate_agent_graph(&agent, &graph.config)?;
    lida_runtime::registry::check_params(&agent, &world.config, &graph)?;
    if graph.config.externals().next().is_some() {
        if args.state_dir.is_some() || resume.is_some() {
            anyhow::bail!("--state-dir and --resume need a graph without external components");
        }
        // External components are processes: the built-in ones run here, as nodes around an
        // embedded router, and the externals are started and supervised as in `lida launch`.
        return crate::watch::run_with_externals(&args, &configs, &agent, &world.config, graph);
    }
    let run_id = match &resume {
        Some((_, id, _)) => id.clone(),
        None => format!("run-{}", args.seed),
    };
    let protocol = protocol_of(&args, &run_id, &graph.config);
    let codelets = !protocol.codelets.is_empty();
    let mut trace = open_trace(
        &args,
        &world.config,
        resume.as_ref().map(|r| &r.2),
        codelets,
    )?;
    let mut recorder = crate::watch::recorder(&args, &protocol, &agent, &world, &graph.config)?;
    let mut viewer = crate::watch::viewer(&args, &agent.config, &world.config)?;
    let writer = checkpoint_writer(&args, resume.as_ref(), &run_id)?;
    let mut save = |mut checkpoint: PendingCheckpoint, observer: &mut Observed<'_>| {
        if let Some(trace) = observer.0.as_mut() {
            checkpoint.trace_len = Some(trace.len().map_err(|e| CheckpointError::Io {
                path: args.trace.clone().unwrap_or_default(),
                source: std::io::Error::other(format!("{e:#}")),
            })?);
        }
        if let Some(writer) = &writer {
            writer.send(checkpoint);
        }
        Ok(())
    };
    let control = RunControl {
        resume: resume.map(|(_, _, checkpoint)| checkpoint),
        checkpoints: writer
            .is_some()
            .then_some(&mut save as CheckpointHook<'_, Observed<'_>>),
    };
    // The graph's schedule, executed here over the registry's modules.
    let observer = &mut (&mut trace, (&mut recorder, &mut viewer));
    let configs = (&graph.config, &agent.config, &world.config);
    let report = execute(
        args.metrics.as_deref(),
        configs,
        &protocol,
        observer,
        control,
    )?;
    if let Some(trace) = trace {
        trace.finish()?;
    }
    crate::watch::finish_recording(recorder, &args)?;
    let saved = writer.map_or(Ok(()), lida_runtime::CheckpointWriter::finish);
    crate::watch::finish_viewer(viewer);
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_report(&agent.config.name, &protocol, &report);
    }
    saved.context("a checkpoint was not written (the one before it stays)")
}

/// Runs the graph's schedule here over the registry's modules; with `metrics` (`--metrics
/// ADDR`), every instance metered and served there while it runs.
fn execute<O: lida_runtime::Observer>(
    metrics: Option<&str>,
    (graph, agent, world): (
        &lida_graph::Graph,
        &lida_core::config::AgentConfig,
        &lida_core::config::WorldConfig,
    ),
    protocol: &Protocol,
    observer: &mut O,
    control: RunControl<'_, O>,
) -> Result<RunReport> {
    let Some(addr) = metrics else {
        return Ok(run_graph_in_process(
            graph, agent, world, protocol, observer, control,
        )?);
    };
    let (executor, mut world) = metered(graph, agent, world, protocol)?;
    let run = protocol.run_id.as_str();
    let served = lida_metrics::http::MetricsServer::registry(addr, lida_metrics::global(), run)?;
    eprintln!("metrics: http://{}/metrics", served.addr());
    Ok(lida_runtime::run_controlled(
        executor, &mut world, protocol, observer, control,
    )?)
}

/// The run's executor with every instance metered (`--metrics`), and its world: what
/// `run_graph_in_process` builds.
fn metered(
    graph: &lida_graph::Graph,
    agent: &lida_core::config::AgentConfig,
    world: &lida_core::config::WorldConfig,
    protocol: &Protocol,
) -> Result<(lida_runtime::Executor, lida_environment::World)> {
    let policies = lida_sms::PolicyRegistry::with_builtins();
    let ctx = lida_runtime::BuildContext::new(agent, world, protocol.seed, &policies)?;
    let mut executor = lida_runtime::Executor::new(graph, &ctx)?;
    executor.metered(lida_metrics::global(), protocol.run_id.as_str());
    Ok((
        executor,
        lida_environment::World::seeded(world, protocol.seed)?,
    ))
}

/// The writer of the run's checkpoints into its state directory (the resumed one's, or a new
/// one with the run's manifest), if it keeps one: on a thread of its own, so that the disk
/// never holds up the cycles.
fn checkpoint_writer(
    args: &RunArgs,
    resume: Option<&Resumed>,
    run_id: &str,
) -> Result<Option<lida_runtime::CheckpointWriter>> {
    let state = match (resume, &args.state_dir) {
        (Some((state, ..)), _) => state.clone(),
        (None, Some(dir)) => crate::state::create(dir, &crate::state::Manifest::of(args, run_id))?,
        (None, None) => return Ok(None),
    };
    Ok(Some(lida_runtime::CheckpointWriter::spawn(state)))
}

pub(crate) fn print_report(name: &str, protocol: &Protocol, report: &RunReport) {
    println!(
        "agent {name}, seed {}, {} trials × {} steps",
        protocol.seed, protocol.trials, protocol.steps
    );
    // Trials count from 0 here as in stamps, traces, the JSON report and world files.
    println!("trial    box dist (m)    box displ. (m)     pusher avg reward");
    for t in &report.trials {
        let avg = if t.steps == 0 {
            0.0
        } else {
            t.tracked_reward_sum / f64::from(t.steps)
        };
        println!(
            "{:>5}  {:>14.4}  {:>16.4}  {:>20.4}",
            t.trial, t.metrics.box_distance_m, t.metrics.box_displacement_m, avg
        );
    }
    for t in &report.trials {
        for event in &t.metrics.events {
            println!("event {event}");
        }
    }
    let total: f64 = report.trials.iter().map(|t| t.metrics.box_distance_m).sum();
    println!(
        "total  {total:>14.4}  {:>16}  {:>20.4}",
        "",
        report.tracked_avg_reward()
    );
    println!(
        "{} steps, {} broadcasts, {} reward updates, {} commands unrewarded",
        report.steps_run, report.broadcasts, report.reward_updates, report.missed_updates
    );
    if report.dropped_messages > 0 {
        println!(
            "{} messages dropped from the bus (undecodable, another run's, or out of step)",
            report.dropped_messages
        );
    }
    for change in &report.param_changes {
        println!(
            "live change: {} from trial {} step {}",
            change.describe(),
            change.trial,
            change.step
        );
    }
}
