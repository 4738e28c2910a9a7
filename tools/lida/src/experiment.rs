//! `lida experiment`: the paper's six conditions (or the agents given) over many seeds, run in
//! parallel across cores, aggregated into Table 1, Figure 5, runs.csv and summary.json.

use crate::defaults;
use anyhow::{Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use lida_core::RunId;
use lida_core::config::{AgentConfig, WorldConfig};
use lida_experiment::{ConditionResult, Protocol as OutputProtocol, RunRecord};
use lida_runtime::{Protocol, RunReport, run_in_process};
use rayon::prelude::*;
use std::path::PathBuf;
use std::time::Duration;

/// Arguments of `lida experiment`.
#[derive(Args, Debug)]
pub struct ExperimentArgs {
    /// World config (TOML); the shipped one is built in (used when the working directory has
    /// no such file).
    #[arg(long, default_value_os_t = defaults::world())]
    world: PathBuf,
    /// Seeds per condition (seeds first_seed .. first_seed + seeds).
    #[arg(long, default_value_t = 30)]
    seeds: u32,
    /// First seed.
    #[arg(long, default_value_t = 0)]
    first_seed: u64,
    /// Trials per run.
    #[arg(long, default_value_t = 10)]
    trials: u32,
    /// Steps per trial.
    #[arg(long, default_value_t = 500)]
    steps: u32,
    /// The pusher's average reward is sampled every this many steps (Figure 5).
    #[arg(long, default_value_t = 50)]
    sample_every: u32,
    /// Output directory.
    #[arg(long, default_value = "out/experiment")]
    out: PathBuf,
    /// Worker threads (default: one per core).
    #[arg(long)]
    jobs: Option<usize>,
    /// Agent configs, one per condition (default: the paper's six, `agent_configs/*.toml`,
    /// built in like the world).
    agents: Vec<PathBuf>,
}

/// Runs `lida experiment`.
pub fn run(args: ExperimentArgs) -> Result<()> {
    let configs = defaults::Configs::default();
    let world = configs.load_world(&args.world)?;
    lida_config::validate_world(&world).map_err(|e| configs.shown(e))?;
    let agents = load_agents(&configs, &args.agents, &world.config)?;
    let tasks: Vec<(usize, u64)> = (0..agents.len())
        .flat_map(|c| (0..u64::from(args.seeds)).map(move |s| (c, args.first_seed + s)))
        .collect();
    let (reports, elapsed) = run_tasks(&args, &agents, &world.config, &tasks)?;
    let mut conditions: Vec<ConditionResult> = agents
        .iter()
        .map(|a| ConditionResult {
            name: a.name.clone(),
            runs: Vec::new(),
        })
        .collect();
    for (&(c, seed), report) in tasks.iter().zip(reports) {
        let report = report?;
        conditions[c]
            .runs
            .push(record(&agents[c].name, seed, &report));
    }
    let protocol = OutputProtocol {
        world: args.world.display().to_string(),
        trials: args.trials,
        steps_per_trial: args.steps,
        seeds: args.seeds,
        first_seed: args.first_seed,
        sample_every: args.sample_every,
        gamma: agents.first().map(|a| a.sms.gamma),
        epsilon: agents.first().map(|a| a.sms.epsilon),
    };
    let summary = lida_experiment::write_outputs(&args.out, &protocol, &conditions)
        .with_context(|| format!("writing outputs to {}", args.out.display()))?;
    eprintln!(
        "{} runs ({} conditions × {} seeds × {} trials × {} steps) in {:.2} s; outputs in {}",
        tasks.len(),
        agents.len(),
        args.seeds,
        args.trials,
        args.steps,
        elapsed.as_secs_f64(),
        args.out.display()
    );
    print!("{}", lida_experiment::render_table(&summary));
    Ok(())
}

/// The conditions: the agent configs at `paths` (default: the paper's six), each validated
/// against `world`, with distinct names.
fn load_agents(
    configs: &defaults::Configs,
    paths: &[PathBuf],
    world: &WorldConfig,
) -> Result<Vec<AgentConfig>> {
    let paths: Vec<PathBuf> = if paths.is_empty() {
        defaults::conditions().map(defaults::condition).collect()
    } else {
        paths.to_vec()
    };
    let mut agents: Vec<AgentConfig> = Vec::with_capacity(paths.len());
    for path in &paths {
        let agent = configs.load_agent(path)?;
        lida_config::validate_agent(&agent, world).map_err(|e| configs.shown(e))?;
        if agents.iter().any(|a| a.name == agent.config.name) {
            anyhow::bail!(
                "two agents are named `{}` ({}): condition names must differ",
                agent.config.name,
                path.display()
            );
        }
        agents.push(agent.config);
    }
    Ok(agents)
}

/// Runs every (condition, seed) of `tasks` in process, in parallel on `args.jobs` threads
/// with a progress bar: the reports in task order, and the time they took together.
fn run_tasks(
    args: &ExperimentArgs,
    agents: &[AgentConfig],
    world: &WorldConfig,
    tasks: &[(usize, u64)],
) -> Result<(Vec<Result<RunReport>>, Duration)> {
    let progress = ProgressBar::new(tasks.len() as u64).with_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} runs ({eta} left) {msg}",
        )
        .context("progress bar template")?,
    );
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs.unwrap_or(0))
        .build()
        .context("starting worker threads")?;
    let started = std::time::Instant::now();
    let reports: Vec<Result<RunReport>> = pool.install(|| {
        tasks
            .par_iter()
            .map(|&(c, seed)| {
                let protocol = Protocol {
                    run_id: RunId::new(format!("experiment-{}-{seed}", agents[c].name)),
                    seed,
                    trials: args.trials,
                    steps: args.steps,
                    sample_every: args.sample_every,
                    ..Protocol::default()
                };
                let report = run_in_process(&agents[c], world, &protocol, &mut ())
                    .with_context(|| format!("condition {} seed {seed}", agents[c].name));
                progress.inc(1);
                report
            })
            .collect()
    });
    progress.finish_and_clear();
    Ok((reports, started.elapsed()))
}

fn record(condition: &str, seed: u64, report: &RunReport) -> RunRecord {
    RunRecord {
        condition: condition.to_owned(),
        seed,
        trial_box_distance_m: report
            .trials
            .iter()
            .map(|t| t.metrics.box_distance_m)
            .collect(),
        trial_box_displacement_m: report
            .trials
            .iter()
            .map(|t| t.metrics.box_displacement_m)
            .collect(),
        pusher_reward_curve: report.tracked_reward_curve.clone(),
        pusher_reward_sum: report.tracked_reward_sum,
        steps_run: report.steps_run,
        reward_updates: report.reward_updates,
        broadcasts: report.broadcasts,
    }
}
