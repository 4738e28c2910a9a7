//! `lida bench --workers`: a sweep handed to one `lida worker` and to two (`lida sweep
//! --workers`), in runs per second, next to the same sweep on one local thread and on two (the
//! control: what a second core gives at all on this machine at the time). The grid is
//! the paper's sweep (its eight cells) over `SEEDS` seeds; the router is embedded in this
//! process on a free loopback port, each worker is a child process with one slot, started and
//! serving before the clock starts. Medians of alternating rounds; nothing is asserted.

use super::median;
use crate::defaults::Configs;
use crate::dispatch::{Pool, run_on_workers};
use anyhow::{Context, Result};
use lida_sweep::{PreparedCell, RunPlan};
use lida_transport::{Mode, SessionOptions};
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Seeds of each cell.
const SEEDS: u64 = 4;
/// Rounds of (one worker, two workers, one local thread, two local threads).
const ROUNDS: usize = 3;

/// Worker processes, killed when dropped.
struct Workers(Vec<Child>);

impl Drop for Workers {
    fn drop(&mut self) {
        for child in &mut self.0 {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

/// Starts `count` one-slot workers of the router at `endpoint`, each serving when this returns.
fn start_workers(endpoint: &str, count: usize, round: usize) -> Result<Workers> {
    let mut workers = Workers(Vec::new());
    for k in 0..count {
        let name = format!("bench-{}-{round}-{k}", std::process::id());
        let mut child = Command::new(std::env::current_exe()?)
            .args([
                "worker",
                "--connect",
                endpoint,
                "--jobs",
                "1",
                "--name",
                &name,
            ])
            .env("RUST_LOG", "error")
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .context("starting a worker")?;
        let stderr = child.stderr.take().context("the worker's stderr")?;
        workers.0.push(child);
        let mut lines = BufReader::new(stderr).lines();
        let line = lines.next().context("the worker ended")??;
        anyhow::ensure!(line.contains("connected to"), "worker: {line}");
        std::thread::spawn(move || for _ in lines {});
    }
    Ok(workers)
}

/// Runs per second of the sweep of `tasks` on `count` workers, into a fresh database.
fn on_workers(
    tasks: &[(&PreparedCell, u64)],
    cells: &[PreparedCell],
    plan: RunPlan,
    (endpoint, count, round): (&str, usize, usize),
    db_path: &Path,
) -> Result<f64> {
    let _workers = start_workers(endpoint, count, round)?;
    let mut db = super::sweep::fresh_db(cells, plan, db_path)?;
    let pool = Pool {
        connect: vec![endpoint.to_owned()],
        zenoh_config: None,
        wait: Duration::from_secs(30),
    };
    let started = Instant::now();
    run_on_workers(tasks, plan, &mut db, &pool)?;
    Ok(tasks.len() as f64 / started.elapsed().as_secs_f64())
}

/// Runs the workers bench and prints its rows.
pub fn run(configs: &Configs, dir: &Path) -> Result<()> {
    let (cells, plan) = super::sweep::paper_sweep(configs)?;
    let tasks: Vec<(&PreparedCell, u64)> = cells
        .iter()
        .flat_map(|c| (0..SEEDS).map(move |s| (c, s)))
        .collect();
    let endpoint = lida_transport::session::free_loopback_endpoint()?;
    let _router = lida_transport::open(&SessionOptions {
        mode: Mode::Router,
        listen: vec![endpoint.clone()],
        connect: Vec::new(),
        config_file: None,
        config_text: None,
        lease: None,
    })?;
    let db = dir.join("workers.sqlite");
    let (mut one, mut two, mut local, mut local2) = (vec![], vec![], vec![], vec![]);
    for round in 0..ROUNDS {
        let rate = |count| on_workers(&tasks, &cells, plan, (&endpoint, count, round), &db);
        one.push(rate(1).context("1 worker")?);
        two.push(rate(2).context("2 workers")?);
        let threads = |jobs| super::sweep::sweep_once(&cells, plan, jobs, &db);
        local.push(threads(1).context("1 job")?.0);
        local2.push(threads(2).context("2 jobs")?.0);
    }
    let (one, two) = (median(one), median(two));
    let (local, local2) = (median(local), median(local2));
    println!(
        "sweep on workers: the paper's {} cells × {SEEDS} seeds = {} runs of {} × {}, over \
         Zenoh on loopback, one slot per worker (medians of {ROUNDS})",
        cells.len(),
        tasks.len(),
        plan.trials,
        plan.steps
    );
    println!("  1 local job  {local:>8.2} runs/s");
    println!(
        "  2 local jobs {local2:>8.2} runs/s   {:.2}× 1 local job (what a second thread gets \
         on this machine now)",
        local2 / local
    );
    println!(
        "  1 worker     {one:>8.2} runs/s   {:.2}× 1 local job",
        one / local
    );
    println!(
        "  2 workers    {two:>8.2} runs/s   {:.2}× 1 worker",
        two / one
    );
    Ok(())
}
