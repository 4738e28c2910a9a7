//! `lida experiment`: the paper's six conditions (or the agents given) over many seeds, run in
//! parallel across cores, aggregated into Table 1, Figure 5, runs.csv and summary.json. It is
//! the paper's preset of `lida sweep`: the same loading, runs and database.

use crate::{defaults, sweep};
use anyhow::{Context, Result};
use clap::Args;
use lida_experiment::{ConditionResult, Protocol as OutputProtocol, RunRecord};
use lida_runtime::RunReport;
use lida_sweep::{PreparedCell, ResultsDb, RunPlan, SweepFile};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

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

/// Runs `lida experiment`: the paper's sweep preset. It writes the sweep of the conditions
/// and the protocol asked for to `DIR/experiment.toml`, runs it as `lida sweep` does into a
/// fresh `DIR/results.sqlite`, and writes Table 1, Figure 5, runs.csv and summary.json from
/// the database.
pub fn run(args: ExperimentArgs) -> Result<()> {
    let configs = defaults::Configs::default();
    let world = configs.load_world(&args.world)?;
    lida_config::validate_world(&world).map_err(|e| configs.shown(e))?;
    let file = experiment_sweep(&args)?;
    // The agents' own errors first, naming their files as `lida run` does (the sweep's would
    // name the experiment.toml written below).
    for agent in &args.agents {
        let agent = configs.load_agent(agent)?;
        lida_config::validate_agent(&agent, &world.config).map_err(|e| configs.shown(e))?;
    }
    let cells =
        lida_sweep::prepare(&file, &sweep::Files(&configs)).map_err(|e| configs.shown(e))?;
    check_names(&cells)?;
    // Only valid input leaves files behind.
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    std::fs::write(&file.path, &file.text)
        .with_context(|| format!("writing {}", file.path.display()))?;
    let plan = RunPlan {
        trials: args.trials,
        steps: args.steps,
        sample_every: args.sample_every,
    };
    let db = fresh_db(&args.out, &file, &cells, plan)?;
    let seeds = file.spec.seeds.get_ref().list();
    let tasks: Vec<_> = cells
        .iter()
        .flat_map(|c| seeds.iter().map(move |&s| (c, s)))
        .collect();
    let started = std::time::Instant::now();
    let db = Mutex::new(db);
    sweep::run_tasks(&tasks, plan, args.jobs, &db)?;
    let elapsed = started.elapsed();
    let reports = db
        .into_inner()
        .map_err(|_| anyhow::anyhow!("a worker panicked while writing"))?
        .reports()?;
    let mut conditions: Vec<ConditionResult> = cells
        .iter()
        .map(|c| ConditionResult {
            name: c.agent.name.clone(),
            runs: Vec::new(),
        })
        .collect();
    for (cell, seed, report) in &reports {
        let condition = &mut conditions[*cell as usize];
        let record = record(&condition.name, *seed, report);
        condition.runs.push(record);
    }
    let protocol = OutputProtocol {
        world: args.world.display().to_string(),
        trials: args.trials,
        steps_per_trial: args.steps,
        seeds: args.seeds,
        first_seed: args.first_seed,
        sample_every: args.sample_every,
        gamma: cells.first().map(|c| c.agent.sms.gamma),
        epsilon: cells.first().map(|c| c.agent.sms.epsilon),
    };
    let summary = lida_experiment::write_outputs(&args.out, &protocol, &conditions)
        .with_context(|| format!("writing outputs to {}", args.out.display()))?;
    eprintln!(
        "{} runs ({} conditions × {} seeds × {} trials × {} steps) in {:.2} s; outputs in {}",
        tasks.len(),
        cells.len(),
        args.seeds,
        args.trials,
        args.steps,
        elapsed.as_secs_f64(),
        args.out.display()
    );
    print!("{}", lida_experiment::render_table(&summary));
    Ok(())
}

/// A fresh `DIR/results.sqlite` holding the sweep file and its cells: an experiment's outputs
/// are always those of the runs just made.
fn fresh_db(
    dir: &Path,
    file: &SweepFile,
    cells: &[PreparedCell],
    plan: RunPlan,
) -> Result<ResultsDb> {
    let db_path = dir.join("results.sqlite");
    for suffix in ["", "-wal", "-shm"] {
        let path = PathBuf::from(format!("{}{suffix}", db_path.display()));
        if path.exists() {
            std::fs::remove_file(&path).with_context(|| format!("removing {}", path.display()))?;
        }
    }
    let mut db =
        ResultsDb::open(&db_path).with_context(|| format!("opening {}", db_path.display()))?;
    db.record_sweep(&file.path, &file.text, &sweep::now_utc())?;
    let hashed: Vec<_> = cells
        .iter()
        .map(|c| (c.spec.clone(), c.config_hash.clone()))
        .collect();
    db.sync_cells(&hashed, plan)?;
    Ok(db)
}

/// The experiment as a sweep file, to be written to `DIR/experiment.toml`: the conditions as
/// given (default the paper's six), the seeds and protocol of the flags.
fn experiment_sweep(args: &ExperimentArgs) -> Result<SweepFile> {
    let agents: Vec<PathBuf> = if args.agents.is_empty() {
        defaults::conditions().map(defaults::condition).collect()
    } else {
        args.agents.clone()
    };
    let quoted = |p: &Path| toml::Value::String(p.display().to_string()).to_string();
    let agents: Vec<String> = agents.iter().map(|p| quoted(p)).collect();
    let text = format!(
        "# Written by `lida experiment`; `lida sweep` run from the same directory runs it the same way.\n\
         name = \"experiment\"\nagents = [{}]\nworlds = [{}]\n\
         seeds = {{ from = {}, count = {} }}\ntrials = {}\nsteps = {}\nsample_every = {}\n",
        agents.join(", "),
        quoted(&args.world),
        args.first_seed,
        args.seeds,
        args.trials,
        args.steps,
        args.sample_every
    );
    Ok(SweepFile::parse(&args.out.join("experiment.toml"), text)?)
}

/// Conditions go by their agents' names: these must differ.
fn check_names(cells: &[PreparedCell]) -> Result<()> {
    for (k, cell) in cells.iter().enumerate() {
        if cells[..k].iter().any(|c| c.agent.name == cell.agent.name) {
            anyhow::bail!(
                "two agents are named `{}` ({}): condition names must differ",
                cell.agent.name,
                cell.spec.agent
            );
        }
    }
    Ok(())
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
