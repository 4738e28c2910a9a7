//! `lida sweep SWEEP.toml`: every cell of a sweep's grid × its seeds, run in process in
//! parallel, each run's rows written to `DIR/results.sqlite` in one transaction as it ends.
//! Run again, it does only the runs the database lacks. `--shard i/N` runs one shard of the
//! grid, `lida sweep merge` joins the shards' databases.

use crate::defaults;
use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use lida_config::ConfigError;
use lida_sweep::{DbError, PreparedCell, Resolve, ResultsDb, RunPlan, Shard, SweepFile};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// Arguments of `lida sweep`.
#[derive(Args, Debug)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct SweepArgs {
    #[command(subcommand)]
    command: Option<SweepCommand>,
    /// The sweep file (TOML): agents, worlds, seeds, trials, steps, `[[axis]]` and `[[cell]]`.
    /// `experiments/paper.toml` is built in (used when the working directory has no such file).
    #[arg(required = true)]
    file: Option<PathBuf>,
    /// Output directory (default `out/sweep/<name>`); the results go to `results.sqlite` there.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads (default: one per core).
    #[arg(long, conflicts_with = "workers")]
    jobs: Option<usize>,
    /// Hand the runs to `lida worker`s over Zenoh (at the router of `--connect`) instead of
    /// running them here; each run's rows are written as it returns.
    #[arg(long, requires = "connect")]
    workers: bool,
    /// The Zenoh router the workers connect to (e.g. `tcp/10.0.0.1:7447`).
    #[arg(long, requires = "workers")]
    connect: Vec<String>,
    /// A Zenoh JSON5 config file to start from (e.g. credentials; our settings go over it).
    #[arg(long, requires = "workers")]
    zenoh_config: Option<PathBuf>,
    /// With `--workers`: stop (keeping every run written) after this many seconds without
    /// any live worker.
    #[arg(long, default_value_t = 60, value_name = "SECONDS")]
    wait_workers: u64,
    /// Run only shard i of N (0 <= i < N): the (cell, seed) pairs whose number, in grid order
    /// (cell after cell, each cell's seeds in the file's order), is i modulo N. Join the
    /// shards' databases with `lida sweep merge`.
    #[arg(long, value_name = "i/N")]
    shard: Option<Shard>,
}

/// The subcommands of `lida sweep`.
#[derive(Subcommand, Debug)]
enum SweepCommand {
    /// Merge the databases of a sweep's shards into OUT/results.sqlite: each shard must hold
    /// the same sweep file and cells, a run two of them hold must have the same rows; merging
    /// again adds nothing.
    Merge(MergeArgs),
}

/// Arguments of `lida sweep merge`.
#[derive(Args, Debug)]
struct MergeArgs {
    /// The output directory (its results.sqlite is created or added to).
    out: PathBuf,
    /// The shards: output directories of `lida sweep --shard` (or their results.sqlite files).
    #[arg(required = true)]
    shards: Vec<PathBuf>,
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

/// A sweep file prepared, its database opened and synced, and the runs it still lacks.
struct Opened {
    file: SweepFile,
    cells: Vec<PreparedCell>,
    plan: RunPlan,
    db: ResultsDb,
    db_path: PathBuf,
}

/// Reads and validates the sweep file, opens its database and adds the cells it lacks.
fn open(args: &SweepArgs, file: &Path, configs: &defaults::Configs) -> Result<Opened> {
    let mut sweep_file = SweepFile::read(&configs.resolve(file)?).map_err(|e| configs.shown(e))?;
    let cells = lida_sweep::prepare(&sweep_file, &Files(configs)).map_err(|e| configs.shown(e))?;
    // The sweep file as the user named it (a built-in one's private copy goes away).
    sweep_file.path = file.to_path_buf();
    let spec = &sweep_file.spec;
    let plan = spec.plan();
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new("out/sweep").join(&spec.name));
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let db_path = out.join("results.sqlite");
    let mut db =
        ResultsDb::open(&db_path).with_context(|| format!("opening {}", db_path.display()))?;
    db.record_sweep(&sweep_file.path, &sweep_file.text, &now_utc())?;
    db.record_build(env!("CARGO_PKG_VERSION"), &crate::revision::git_revision())?;
    let hashed: Vec<_> = cells
        .iter()
        .map(|c| (c.spec.clone(), c.config_hash.clone()))
        .collect();
    db.sync_cells(&hashed, plan)
        .map_err(|e| changed(&sweep_file, e))?;
    Ok(Opened {
        file: sweep_file,
        cells,
        plan,
        db,
        db_path,
    })
}

/// Runs `lida sweep`.
pub fn run(args: SweepArgs) -> Result<()> {
    if let Some(SweepCommand::Merge(merge)) = &args.command {
        return run_merge(merge);
    }
    let file = args.file.as_deref().context("a sweep file is needed")?;
    let configs = defaults::Configs::default();
    let Opened {
        file,
        cells,
        plan,
        db,
        db_path,
    } = open(&args, file, &configs)?;
    let spec = &file.spec;
    let done = db.done()?;
    let seeds = spec.seeds.get_ref().list();
    let total = cells.len() * seeds.len();
    let shard = args.shard.unwrap_or(Shard::ALL);
    let mine = lida_sweep::shard::pairs(cells.len() as u32, &seeds, shard);
    let tasks: Vec<(&PreparedCell, u64)> = mine
        .iter()
        .filter(|pair| !done.contains(pair))
        .map(|&(cell, seed)| (&cells[cell as usize], seed))
        .collect();
    let of_shard = match args.shard {
        Some(shard) => format!(", {} in shard {shard}", mine.len()),
        None => String::new(),
    };
    eprintln!(
        "sweep `{}`: {} cells × {} seeds = {total} runs{of_shard}, {} already in {}",
        spec.name,
        cells.len(),
        seeds.len(),
        mine.len() - tasks.len(),
        db_path.display()
    );
    let started = std::time::Instant::now();
    let db = if args.workers {
        on_workers(&args, &tasks, plan, db)?
    } else {
        let db = Mutex::new(db);
        run_tasks(&tasks, plan, args.jobs, &db)?;
        db.into_inner()
            .map_err(|_| anyhow::anyhow!("a worker panicked while writing"))?
    };
    eprintln!(
        "{} runs in {:.2} s; results in {}",
        tasks.len(),
        started.elapsed().as_secs_f64(),
        db_path.display()
    );
    let means = db.cell_means()?;
    print!("{}", render_means(&means));
    Ok(())
}

/// `--workers`: the runs handed to `lida worker`s over Zenoh, each written as it returns.
#[cfg(feature = "bus")]
fn on_workers(
    args: &SweepArgs,
    tasks: &[(&PreparedCell, u64)],
    plan: RunPlan,
    mut db: ResultsDb,
) -> Result<ResultsDb> {
    let pool = crate::dispatch::Pool {
        connect: args.connect.clone(),
        zenoh_config: args.zenoh_config.clone(),
        wait: std::time::Duration::from_secs(args.wait_workers),
    };
    let by_worker = crate::dispatch::run_on_workers(tasks, plan, &mut db, &pool)?;
    eprintln!("{by_worker}");
    Ok(db)
}

/// `--workers` in a build without the bus: refused.
#[cfg(not(feature = "bus"))]
fn on_workers(
    _: &SweepArgs,
    _: &[(&PreparedCell, u64)],
    _: RunPlan,
    _: ResultsDb,
) -> Result<ResultsDb> {
    Err(crate::watch::needs_bus("--workers"))
}

/// Runs `lida sweep merge`.
fn run_merge(args: &MergeArgs) -> Result<()> {
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let db_path = args.out.join("results.sqlite");
    let mut db =
        ResultsDb::open(&db_path).with_context(|| format!("opening {}", db_path.display()))?;
    for shard in &args.shards {
        let path = if shard.is_dir() {
            shard.join("results.sqlite")
        } else {
            shard.clone()
        };
        let merged = db.merge(&path).map_err(|e| match e {
            DbError::NotMergeable { why, .. } => {
                ConfigError::file(&path, format!("cannot merge: {why}")).into()
            }
            other => anyhow::Error::new(other).context(format!("merging {}", path.display())),
        })?;
        eprintln!(
            "{}: {} runs, {} new",
            path.display(),
            merged.runs,
            merged.added
        );
    }
    let means = db.cell_means()?;
    let runs: u32 = means.iter().map(|m| m.runs).sum();
    eprintln!("{runs} runs in {}", db_path.display());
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
pub(crate) fn stop_on_ctrl_c() -> Result<Arc<AtomicBool>> {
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
                let outcome = cell
                    .run(plan, seed)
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
