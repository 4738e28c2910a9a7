//! `lida run`: one agent, one world, the paper's protocol, in one process.

use crate::defaults;
use crate::trace::TraceWriter;
use anyhow::Result;
use clap::Args;
use lida_core::RunId;
use lida_runtime::{Protocol, RunReport, run_in_process};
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
}

/// Runs `lida run`.
pub fn run(args: RunArgs) -> Result<()> {
    let configs = defaults::Configs::default();
    let (agent, world) = configs.load_pair(&args.agent, &args.world)?;
    let graph = lida_config::graph_or_default(args.graph.as_deref())?;
    lida_config::validate_agent_graph(&agent, &graph.config)?;
    if graph.config.externals().next().is_some() {
        // External components are processes: the built-in ones run here, as nodes around an
        // embedded router, and the externals are started and supervised as in `lida launch`.
        return crate::launch::run_in_process_with_externals(
            &args,
            &configs,
            &agent,
            &world.config,
            graph,
        );
    }
    let protocol = Protocol {
        run_id: RunId::new(format!("run-{}", args.seed)),
        seed: args.seed,
        trials: args.trials,
        steps: args.steps,
        ..Protocol::default()
    };
    let mut trace = args
        .trace
        .as_deref()
        .map(|path| TraceWriter::create(path, &world.config, args.seed))
        .transpose()?;
    let mut recorder = match &args.record {
        Some(path) => Some(lida_record::BackgroundRecorder::create(
            path,
            &crate::record::run_info(&protocol, &agent, &world, &graph.config, "in-process"),
        )?),
        None => None,
    };
    let report = run_in_process(
        &agent.config,
        &world.config,
        &protocol,
        &mut (&mut trace, &mut recorder),
    )?;
    if let Some(trace) = trace {
        trace.finish()?;
    }
    if let Some(recorder) = recorder {
        let n = recorder.finish()?;
        eprintln!(
            "recorded {n} messages to {}",
            args.record
                .as_deref()
                .unwrap_or(std::path::Path::new("?"))
                .display()
        );
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_report(&agent.config.name, &protocol, &report);
    }
    Ok(())
}

pub(crate) fn print_report(name: &str, protocol: &Protocol, report: &RunReport) {
    println!(
        "agent {name}, seed {}, {} trials × {} steps",
        protocol.seed, protocol.trials, protocol.steps
    );
    println!("trial    box dist (m)    box displ. (m)     pusher avg reward");
    for t in &report.trials {
        let avg = if t.steps == 0 {
            0.0
        } else {
            t.tracked_reward_sum / f64::from(t.steps)
        };
        println!(
            "{:>5}  {:>14.4}  {:>16.4}  {:>20.4}",
            t.trial + 1,
            t.metrics.box_distance_m,
            t.metrics.box_displacement_m,
            avg
        );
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
}
