//! `lida sweep SWEEP.toml`: every cell of a sweep's grid × its seeds, run in process in
//! parallel, each run's rows written to `DIR/results.sqlite` in one transaction as it ends.
//! Run again, it does only the runs the database lacks.

use crate::defaults;
use anyhow::{Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use lida_config::ConfigError;
use lida_sweep::{DbError, PreparedCell, Resolve, ResultsDb, RunPlan, SweepFile};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// Arguments of `lida sweep`.
#[derive(Args, Debug)]
pub struct SweepArgs {
    /// The sweep file (TOML): agents, worlds, seeds, trials, steps, `[[axis]]` and `[[cell]]`.
    /// `experiments/paper.toml` is built in (used when the working directory has no such file).
    file: PathBuf,
    /// Output directory (default `out/sweep/<name>`); the results go to `results.sqlite` there.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads (default: one per core).
    #[arg(long)]
    jobs: Option<usize>,
}

/// Files named in a sweep file: relative to it; a shipped name that is not there is the
/// working directory's file or the built-in copy.
pub(crate) struct Files<'a>(pub(crate) &'a defaults::Configs);

impl Resolve for Files<'_> {
    fn resolve(&self, written: &str, dir: &Path) -> PathBuf {
        let beside = dir.join(written);
        if beside.exists() {
            return beside;
        }
        self.0.resolve(Path::new(written)).unwrap_or(beside)
    }

    fn shown(&self, error: ConfigError) -> ConfigError {
        self.0.shown(error)
    }
}

/// Runs `lida sweep`.
pub fn run(args: SweepArgs) -> Result<()> {
    let configs = defaults::Configs::default();
    let mut file = SweepFile::read(&configs.resolve(&args.file)?).map_err(|e| configs.shown(e))?;
    let cells = lida_sweep::prepare(&file, &Files(&configs)).map_err(|e| configs.shown(e))?;
    // The sweep file as the user named it (a built-in one's private copy goes away).
    file.path.clone_from(&args.file);
    let spec = &file.spec;
    let plan = RunPlan {
        trials: spec.trials,
        steps: spec.steps,
        sample_every: spec.sample_every,
    };
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new("out/sweep").join(&spec.name));
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let db_path = out.join("results.sqlite");
    let mut db =
        ResultsDb::open(&db_path).with_context(|| format!("opening {}", db_path.display()))?;
    db.record_sweep(&file.path, &file.text, &now_utc())?;
    let hashed: Vec<_> = cells
        .iter()
        .map(|c| (c.spec.clone(), c.config_hash.clone()))
        .collect();
    db.sync_cells(&hashed, plan)
        .map_err(|e| changed(&file, e))?;
    let done = db.done()?;
    let seeds = spec.seeds.get_ref().list();
    let total = cells.len() * seeds.len();
    let tasks: Vec<(&PreparedCell, u64)> = cells
        .iter()
        .flat_map(|c| seeds.iter().map(move |&s| (c, s)))
        .filter(|(c, s)| !done.contains(&(c.spec.cell, *s)))
        .collect();
    eprintln!(
        "sweep `{}`: {} cells × {} seeds = {total} runs, {} already in {}",
        spec.name,
        cells.len(),
        seeds.len(),
        total - tasks.len(),
        db_path.display()
    );
    let started = std::time::Instant::now();
    let db = Mutex::new(db);
    run_tasks(&tasks, plan, args.jobs, &db)?;
    eprintln!(
        "{} runs in {:.2} s; results in {}",
        tasks.len(),
        started.elapsed().as_secs_f64(),
        db_path.display()
    );
    let means = db
        .into_inner()
        .map_err(|_| anyhow::anyhow!("a worker panicked while writing"))?
        .cell_means()?;
    print!("{}", render_means(&means));
    Ok(())
}

/// Per cell: runs, mean summed box distance and mean pusher's average reward, one line each.
fn render_means(means: &[lida_sweep::CellMeans]) -> String {
    let width = means
        .iter()
        .map(|m| m.label.len())
        .max()
        .unwrap_or(0)
        .max(4);
    let mut text = format!("{:width$}  runs  box distance (m)  pusher reward\n", "cell");
    let show = |v: Option<f64>| v.map_or_else(|| "-".to_owned(), |v| format!("{v:.4}"));
    for m in means {
        text.push_str(&format!(
            "{:width$}  {:>4}  {:>16}  {:>13}\n",
            m.label,
            m.runs,
            show(m.box_distance_m),
            show(m.pusher_avg_reward)
        ));
    }
    text
}

/// A sweep stopped by Ctrl-C (or SIGTERM): the runs in flight were finished and written, the
/// rest left for the next `lida sweep` of the same file (exit code 130).
#[derive(Debug)]
pub(crate) struct Interrupted {
    /// Runs written since this invocation started.
    pub written: usize,
    /// Runs this invocation had to do.
    pub total: usize,
    /// Runs still missing.
    pub left: usize,
}

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "interrupted: {} of {} runs written this time; run the same command again to do \
             the remaining {}",
            self.written, self.total, self.left
        )
    }
}

impl std::error::Error for Interrupted {}

/// The first Ctrl-C (or SIGTERM) sets `stop`: no run starts after it, the ones in flight end
/// and are written. A second one exits at once; the run being written is then rolled back by
/// SQLite, so the database still holds whole runs only.
fn stop_on_ctrl_c() -> Result<Arc<AtomicBool>> {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || {
        if flag.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
        eprintln!("\nstopping: finishing the runs in flight (Ctrl-C again to quit now)");
    })
    .context("installing the Ctrl-C handler")?;
    Ok(stop)
}

/// Runs `tasks` on `jobs` threads with a progress bar, each run's rows written as it ends.
/// Ctrl-C stops it between runs with [`Interrupted`].
pub(crate) fn run_tasks(
    tasks: &[(&PreparedCell, u64)],
    plan: RunPlan,
    jobs: Option<usize>,
    db: &Mutex<ResultsDb>,
) -> Result<()> {
    let progress = ProgressBar::new(tasks.len() as u64).with_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} runs ({eta} left) {msg}",
        )
        .context("progress bar template")?,
    );
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.unwrap_or(0))
        .build()
        .context("starting worker threads")?;
    let stop = stop_on_ctrl_c()?;
    let written = AtomicUsize::new(0);
    let result = pool.install(|| {
        tasks
            .par_iter()
            .try_for_each(|&(cell, seed)| -> Result<()> {
                if stop.load(Ordering::SeqCst) {
                    return Ok(());
                }
                let label = &cell.spec.label;
                let outcome =
                    lida_sweep::run_one(&cell.agent, &cell.world, plan, cell.spec.cell, seed)
                        .with_context(|| format!("cell `{label}` seed {seed}"))?;
                db.lock()
                    .map_err(|_| anyhow::anyhow!("a worker panicked while writing"))?
                    .write_run(cell.spec.cell, seed, plan, &outcome)
                    .with_context(|| format!("writing cell `{label}` seed {seed}"))?;
                written.fetch_add(1, Ordering::SeqCst);
                progress.inc(1);
                Ok(())
            })
    });
    progress.finish_and_clear();
    result?;
    let written = written.into_inner();
    if written < tasks.len() {
        return Err(Interrupted {
            written,
            total: tasks.len(),
            left: tasks.len() - written,
        }
        .into());
    }
    Ok(())
}

/// A database that ran another sweep: an input error naming the sweep file (exit 2).
fn changed(file: &SweepFile, error: DbError) -> anyhow::Error {
    match error {
        DbError::CellChanged { .. } | DbError::ProtocolChanged { .. } => {
            ConfigError::file(&file.path, error.to_string()).into()
        }
        other => other.into(),
    }
}

/// The time now, UTC, as `YYYY-MM-DDTHH:MM:SSZ`.
pub(crate) fn now_utc() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let (days, rem) = (secs / 86_400, secs % 86_400);
    // Howard Hinnant's civil_from_days, for days since 1970-01-01 (never negative here).
    let z = days + 719_468;
    let era = z / 146_097;
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + u64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem / 60 % 60,
        rem % 60
    )
}
