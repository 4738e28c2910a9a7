//! `lida bench --sweep`: a sweep's throughput on 1 and 2 worker threads, and what writing its
//! results costs. The grid is the paper's sweep (`experiments/paper.toml`, built in: its eight
//! cells) over its first `SEEDS` seeds, each run written to a fresh `results.sqlite` exactly as
//! `lida sweep` writes it (one transaction per run, behind the database's lock). Nothing is
//! asserted.

use crate::defaults::Configs;
use crate::sweep::Files;
use anyhow::{Context, Result};
use lida_sweep::{PreparedCell, ResultsDb, RunPlan, SweepFile};
use rayon::prelude::*;
use std::path::Path;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Seeds of each cell in the bench.
const SEEDS: u64 = 4;

/// (runs per second, seconds spent writing, seconds in all) of one sweep on `jobs` threads.
/// A new results database at `db_path` (an old one removed) holding `cells` under `plan`.
pub(super) fn fresh_db(cells: &[PreparedCell], plan: RunPlan, db_path: &Path) -> Result<ResultsDb> {
    let _ = std::fs::remove_file(db_path);
    let mut db = ResultsDb::open(db_path)?;
    let hashed: Vec<_> = cells
        .iter()
        .map(|c| (c.spec.clone(), c.config_hash.clone()))
        .collect();
    db.sync_cells(&hashed, plan)?;
    Ok(db)
}

pub(super) fn sweep_once(
    cells: &[PreparedCell],
    plan: RunPlan,
    jobs: usize,
    db_path: &Path,
) -> Result<(f64, f64, f64)> {
    let db = Mutex::new(fresh_db(cells, plan, db_path)?);
    let writing = Mutex::new(Duration::ZERO);
    let tasks: Vec<(&PreparedCell, u64)> = cells
        .iter()
        .flat_map(|c| (0..SEEDS).map(move |s| (c, s)))
        .collect();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(jobs).build()?;
    let started = Instant::now();
    pool.install(|| {
        tasks
            .par_iter()
            .try_for_each(|&(cell, seed)| -> Result<()> {
                let outcome =
                    lida_sweep::run_one(&cell.agent, &cell.world, plan, cell.spec.cell, seed)?;
                let mut db = db.lock().map_err(|_| anyhow::anyhow!("poisoned"))?;
                let t = Instant::now();
                db.write_run(cell.spec.cell, seed, plan, &outcome)?;
                *writing.lock().map_err(|_| anyhow::anyhow!("poisoned"))? += t.elapsed();
                Ok(())
            })
    })?;
    let all = started.elapsed().as_secs_f64();
    let writing = writing
        .into_inner()
        .map_err(|_| anyhow::anyhow!("poisoned"))?;
    Ok((tasks.len() as f64 / all, writing.as_secs_f64(), all))
}

/// The paper's sweep (`experiments/paper.toml`, built in): its cells, validated, and its plan.
pub(super) fn paper_sweep(configs: &Configs) -> Result<(Vec<PreparedCell>, RunPlan)> {
    let file = SweepFile::read(&configs.resolve(Path::new("experiments/paper.toml"))?)
        .map_err(|e| configs.shown(e))?;
    let cells = lida_sweep::prepare(&file, &Files(configs)).map_err(|e| configs.shown(e))?;
    Ok((cells, file.spec.plan()))
}

/// Runs the sweep bench and prints its rows.
pub fn run(configs: &Configs, dir: &Path) -> Result<()> {
    let (cells, plan) = paper_sweep(configs)?;
    let db = dir.join("bench.sqlite");
    let (mut one, mut two, mut shares) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..3 {
        let (rate, writing, all) = sweep_once(&cells, plan, 1, &db).context("1 job")?;
        one.push(rate);
        shares.push(writing / all);
        two.push(sweep_once(&cells, plan, 2, &db).context("2 jobs")?.0);
    }
    let (one, two) = (super::median(one), super::median(two));
    let runs = cells.len() as u64 * SEEDS;
    println!(
        "sweep: the paper's {} cells × {SEEDS} seeds = {runs} runs of 10 × 500 (medians of 3)",
        cells.len()
    );
    println!("  1 job   {one:>8.2} runs/s");
    println!(
        "  2 jobs  {two:>8.2} runs/s   {:.2}× 1 job (goal ≥ 1.8)",
        two / one
    );
    println!(
        "  writing results: {:.2}% of the sweep's time on 1 job (goal ≤ 5%)",
        super::median(shares) * 100.0
    );
    Ok(())
}
