//! `lida lab TASK.toml`: the SMS's learning-rate policies on a canonical task (`lida_lab`):
//! every policy's grid on the tuning seeds, the chosen settings on the held-out seeds, all into
//! `DIR/results.sqlite` (read by `lida report DIR`). Run again, it does only what is missing.

use crate::sweep::{Interrupted, now_utc, stop_on_ctrl_c};
use anyhow::{Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use lida_lab::{LabDb, LabDbError, LabFile, Phase, Plan, Progress};
use lida_transport::SessionOptions;
use std::path::PathBuf;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Arguments of `lida lab`.
#[derive(Args, Debug)]
pub struct LabArgs {
    /// The task file (TOML): the task, its conditions, the seeds, the budget and the policies'
    /// grids (see experiments/lab_*.toml).
    file: PathBuf,
    /// Output directory (default `out/lab/<name>`); the results go to `results.sqlite` there.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads (default: one per core).
    #[arg(long)]
    jobs: Option<usize>,
    /// For `policy = "remote"`: the Zenoh router its servers answer at.
    #[arg(long)]
    connect: Vec<String>,
    /// For `policy = "remote"`: the run id its servers answer under (`lida/<run>/policy/<fsm>`;
    /// the fsm is `estimate`, `bandit` or `w0`..`w19`).
    #[arg(long, default_value = "lab")]
    run_id: String,
}

/// A progress bar per phase, and Ctrl-C.
struct Bars {
    bar: Mutex<Option<ProgressBar>>,
    stop: std::sync::Arc<AtomicBool>,
    total: AtomicUsize,
    written: AtomicUsize,
}

impl Progress for Bars {
    fn start(&self, phase: Phase, total: usize) {
        let style = ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} {msg} ({eta} left)",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar());
        let bar = ProgressBar::new(total as u64).with_style(style);
        bar.set_message(match phase {
            Phase::Tune => "tuning runs",
            Phase::Eval => "held-out runs",
        });
        self.total.fetch_add(total, Ordering::SeqCst);
        if let Some(old) = self
            .bar
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .replace(bar)
        {
            old.finish_and_clear();
        }
    }

    fn tick(&self) {
        self.written.fetch_add(1, Ordering::SeqCst);
        if let Some(bar) = &*self.bar.lock().unwrap_or_else(|e| e.into_inner()) {
            bar.inc(1);
        }
    }

    fn stopped(&self) -> bool {
        self.stop.load(Ordering::SeqCst)
    }
}

/// Runs `lida lab`.
pub fn run(args: LabArgs) -> Result<()> {
    let file = LabFile::read(&args.file)?;
    let mut plan = Plan::new(file)?;
    let mut registry = lida_sms::PolicyRegistry::with_builtins();
    if let Some(p) = plan.policies.iter().find(|p| p.entry.policy == "remote")
        && args.connect.is_empty()
    {
        let m = format!(
            "policy `{}` is remote: give the router its server answers at (--connect)",
            p.label
        );
        return Err(plan.file.error_at(p.offset, "policy", m).into());
    }
    if !args.connect.is_empty() {
        let options = SessionOptions::client(args.connect.clone());
        registry = lida_node::policy::node_registry(&args.run_id, &options);
    }
    plan.validate(&registry)?;
    let out =
        (args.out.clone()).unwrap_or_else(|| PathBuf::from("out/lab").join(&plan.file.spec.name));
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let db_path = out.join("results.sqlite");
    let mut db = LabDb::open(&db_path).with_context(|| format!("opening {}", db_path.display()))?;
    db.record(&plan, &now_utc()).map_err(|e| match e {
        LabDbError::Other(_) => lida_config::ConfigError::file(&db_path, e.to_string()).into(),
        e => anyhow::Error::new(e),
    })?;
    let cells = plan.cells().len();
    eprintln!(
        "lab `{}` ({}): {} policies, {cells} cells × {} tuning seeds, then the chosen settings on {} held-out seeds",
        plan.file.spec.name,
        plan.task().kind(),
        plan.policies.len(),
        plan.tune.len(),
        plan.eval.len()
    );
    let bars = Bars {
        bar: Mutex::new(None),
        stop: stop_on_ctrl_c()?,
        total: AtomicUsize::new(0),
        written: AtomicUsize::new(0),
    };
    let started = std::time::Instant::now();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs.unwrap_or(0))
        .build()
        .context("starting worker threads")?;
    let summary = pool.install(|| lida_lab::run::run(&plan, &registry, &mut db, &bars))?;
    if let Some(bar) = bars.bar.lock().unwrap_or_else(|e| e.into_inner()).take() {
        bar.finish_and_clear();
    }
    let (total, written) = (bars.total.into_inner(), bars.written.into_inner());
    if bars.stop.load(Ordering::SeqCst) {
        return Err(Interrupted {
            written,
            total,
            left: total - written,
        }
        .into());
    }
    if let (n, Some(first)) = &summary.failed {
        eprintln!("{n} runs failed and score as no learning; the first: {first}");
    }
    eprintln!(
        "{} tuning and {} held-out runs in {:.1} s; results in {} (tables: lida report {})",
        summary.ran[0],
        summary.ran[1],
        started.elapsed().as_secs_f64(),
        db_path.display(),
        out.display()
    );
    Ok(())
}
