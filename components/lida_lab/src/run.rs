//! Running a plan: the tuning phase (every cell on the tuning seeds), the choice of settings
//! from the database's runs, then the held-out phase (the chosen cells on the fresh seeds).
//! Runs go in parallel on a thread pool; each is written as it ends, and runs the database
//! already holds are skipped, so a stopped lab resumes.

use crate::db::{LabDb, LabDbError};
use crate::plan::{Cell, Plan};
use crate::select::{Choice, Scores, choose, chosen_cells};
use crate::tasks::Outcome;
use lida_sms::PolicyRegistry;
use rayon::prelude::*;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

/// The two phases of the protocol.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Every setting on the tuning seeds.
    Tune,
    /// The chosen settings on the held-out seeds.
    Eval,
}

/// What a lab run did.
#[derive(Clone, Debug)]
pub struct Summary {
    /// The choices made from the tuning runs.
    pub choices: Vec<Choice>,
    /// Runs done now (not before), per phase.
    pub ran: [usize; 2],
    /// Runs that failed (a policy's error, a divergence), with the first reason.
    pub failed: (usize, Option<String>),
}

/// Hooks of a lab run: progress, and whether to stop.
pub trait Progress: Sync {
    /// `phase` will run `total` runs.
    fn start(&self, phase: Phase, total: usize);
    /// One run ended.
    fn tick(&self);
    /// Whether to stop (after the runs in flight).
    fn stopped(&self) -> bool {
        false
    }
}

impl Progress for () {
    fn start(&self, _: Phase, _: usize) {}
    fn tick(&self) {}
}

/// Runs `plan` (validated) into `db`: tuning, choice, held-out runs.
pub fn run(
    plan: &Plan,
    registry: &PolicyRegistry,
    db: &mut LabDb,
    progress: &dyn Progress,
) -> Result<Summary, LabDbError> {
    let failed = Mutex::new((0, None));
    let tune: Vec<(Cell, u64)> = jobs(&plan.cells(), &plan.tune, db)?;
    let ran_tune = phase(plan, registry, db, &tune, Phase::Tune, progress, &failed)?;
    let choices = choose(plan, &scores(plan, db)?);
    let eval = jobs(&chosen_cells(plan, &choices), &plan.eval, db)?;
    let ran_eval = if progress.stopped() {
        0
    } else {
        phase(plan, registry, db, &eval, Phase::Eval, progress, &failed)?
    };
    Ok(Summary {
        choices,
        ran: [ran_tune, ran_eval],
        failed: failed.into_inner().unwrap_or_else(|e| e.into_inner()),
    })
}

/// Each run's primary score, from the database.
pub fn scores(plan: &Plan, db: &LabDb) -> Result<Scores, LabDbError> {
    let metric = plan.task().metric();
    Ok(primary(&db.outcomes()?, metric.name))
}

/// The primary score `name` of each outcome (NaN where absent).
pub fn primary(outcomes: &std::collections::BTreeMap<(u32, u64), Outcome>, name: &str) -> Scores {
    outcomes
        .iter()
        .map(|(k, o)| (*k, o.scores.get(name).copied().unwrap_or(f64::NAN)))
        .collect()
}

/// The (cell, seed) pairs of `cells` × `seeds` the database lacks.
fn jobs(cells: &[Cell], seeds: &[u64], db: &LabDb) -> Result<Vec<(Cell, u64)>, LabDbError> {
    let done = db.done()?;
    Ok(cells
        .iter()
        .flat_map(|c| seeds.iter().map(move |s| (*c, *s)))
        .filter(|(c, s)| !done.contains(&(c.id, *s)))
        .collect())
}

#[allow(clippy::too_many_arguments)]
fn phase(
    plan: &Plan,
    registry: &PolicyRegistry,
    db: &mut LabDb,
    jobs: &[(Cell, u64)],
    which: Phase,
    progress: &dyn Progress,
    failed: &Mutex<(usize, Option<String>)>,
) -> Result<usize, LabDbError> {
    progress.start(which, jobs.len());
    let db = Mutex::new(db);
    let error: Mutex<Option<LabDbError>> = Mutex::new(None);
    let stop = AtomicBool::new(false);
    let length = plan.task().length();
    let ran = jobs
        .par_iter()
        .filter(|(cell, seed)| {
            if stop.load(Ordering::Relaxed) || progress.stopped() {
                return false;
            }
            let started = std::time::Instant::now();
            let config = plan.config(cell.policy, cell.setting);
            let make = || registry.build(&config);
            let outcome = plan
                .task()
                .run(&plan.conditions[cell.condition], &make, *seed);
            if let Some(why) = &outcome.failed {
                let mut f = failed.lock().unwrap_or_else(|e| e.into_inner());
                f.0 += 1;
                f.1.get_or_insert_with(|| format!("{}, seed {seed}: {why}", plan.cell_label(cell)));
            }
            let elapsed = started.elapsed().as_secs_f64();
            let mut db = db.lock().unwrap_or_else(|e| e.into_inner());
            if let Err(e) = db.write(cell.id, *seed, length, &outcome, elapsed) {
                stop.store(true, Ordering::Relaxed);
                error
                    .lock()
                    .unwrap_or_else(|e| e.into_inner())
                    .get_or_insert(e);
                return false;
            }
            progress.tick();
            true
        })
        .count();
    match error.into_inner().unwrap_or_else(|e| e.into_inner()) {
        Some(e) => Err(e),
        None => Ok(ran),
    }
}
