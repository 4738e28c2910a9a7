//! `lida worker --connect E [--jobs N]`: serves sweep runs over Zenoh to `lida sweep FILE
//! --connect E --workers`.
//!
//! The worker subscribes to its own job key (`lida/sweep/job/<worker>`), then declares its
//! liveliness token `lida/sweep/worker/<worker>/<slots>`, so a sweep that sees the token can
//! already reach it. Each job carries its cell's merged configs (no shared files); the worker
//! acknowledges it at once on `lida/sweep/result/<sweep>`, runs it when one of its `N` slots
//! is free, and puts the outcome (or the error) there. It serves until Ctrl-C or a kill; a
//! sweep whose worker dies hands that worker's runs in flight to the others.

use anyhow::{Context, Result};
use clap::Args;
use lida_sweep::remote::{Job, Reply, Status};
use lida_transport::{SessionOptions, keys};
use std::path::PathBuf;
use std::sync::{Arc, Mutex, mpsc};
use zenoh::{Session, Wait};

/// Arguments of `lida worker`.
#[derive(Args, Debug)]
pub struct WorkerArgs {
    /// The Zenoh router to connect to (e.g. `tcp/10.0.0.1:7447`, a `zenohd`), as the sweep
    /// does.
    #[arg(long, required = true)]
    connect: Vec<String>,
    /// Runs at once (default: one per core).
    #[arg(long)]
    jobs: Option<usize>,
    /// This worker's id (default `<host>-<pid>`): printable ASCII without spaces or
    /// `/ * $ ? # @`.
    #[arg(long)]
    name: Option<String>,
    /// A Zenoh JSON5 config file to start from (e.g. credentials; our settings go over it).
    #[arg(long)]
    zenoh_config: Option<PathBuf>,
}

/// Runs `lida worker`.
pub fn run(args: WorkerArgs) -> Result<()> {
    let slots = args.jobs.unwrap_or_else(|| {
        std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
    });
    anyhow::ensure!(
        slots > 0,
        "--jobs 0: a worker runs at least one job at once"
    );
    let name = args.name.clone().unwrap_or_else(default_name);
    keys::check_run_id(&name).context("--name")?;
    let options = SessionOptions {
        config_file: args.zenoh_config.clone(),
        config_text: None,
        ..SessionOptions::client(args.connect.clone())
    };
    let session = lida_transport::open(&options)?;
    let (tx, rx) = mpsc::channel::<Job>();
    let jobs_key = keys::worker_jobs(&name);
    let acks = (session.clone(), name.clone());
    let _jobs = session
        .declare_subscriber(&jobs_key)
        .callback(move |sample| {
            let key = sample.key_expr().as_str();
            match lida_transport::decode::<Job>(key, &sample.payload().to_bytes()) {
                Ok(job) if keys::valid_chunk(&job.sweep) => {
                    put_reply(&acks.0, &job.sweep, &job.reply(&acks.1, Status::Accepted));
                    let _ = tx.send(job);
                }
                Ok(job) => tracing::warn!("{key}: a job of the invalid sweep id {:?}", job.sweep),
                Err(e) => tracing::warn!("{e}"),
            }
        })
        .wait()
        .map_err(|e| lida_transport::TransportError::declare("subscriber", &jobs_key, e))?;
    let rx = Arc::new(Mutex::new(rx));
    for _ in 0..slots {
        let (rx, session, name) = (rx.clone(), session.clone(), name.clone());
        std::thread::spawn(move || serve(&rx, &session, &name));
    }
    let alive = keys::worker_alive(&name, slots);
    let _token = session
        .liveliness()
        .declare_token(&alive)
        .wait()
        .map_err(|e| lida_transport::TransportError::declare("liveliness token", &alive, e))?;
    eprintln!(
        "worker `{name}`: {slots} slot(s), connected to {}; Ctrl-C stops it",
        args.connect.join(", ")
    );
    let (stop_tx, stop_rx) = mpsc::channel();
    ctrlc::set_handler(move || {
        let _ = stop_tx.send(());
    })
    .context("setting the Ctrl-C handler")?;
    let _ = stop_rx.recv();
    Ok(())
}

/// One slot: runs jobs one after the other and puts their outcomes.
fn serve(rx: &Mutex<mpsc::Receiver<Job>>, session: &Session, name: &str) {
    loop {
        let job = match rx.lock() {
            Ok(rx) => match rx.recv() {
                Ok(job) => job,
                Err(_) => return,
            },
            Err(_) => return,
        };
        let reply = job.run(name);
        if let Status::Failed(why) = &reply.status {
            tracing::warn!("cell `{}` seed {}: {why}", job.label, job.seed);
        }
        put_reply(session, &job.sweep, &reply);
    }
}

/// Puts `reply` on the sweep's result key (blocking rather than dropping under congestion).
fn put_reply(session: &Session, sweep: &str, reply: &Reply) {
    let key = keys::sweep_results(sweep);
    if let Err(e) = session
        .put(&key, lida_transport::encode(reply))
        .congestion_control(zenoh::qos::CongestionControl::Block)
        .wait()
    {
        tracing::warn!("cannot put on `{key}`: {e}");
    }
}

/// `<host>-<pid>`, the host's name reduced to `[A-Za-z0-9._-]`.
fn default_name() -> String {
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| std::fs::read_to_string("/etc/hostname"))
        .unwrap_or_default();
    let host: String = host
        .trim()
        .chars()
        .filter(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-'))
        .collect();
    let host = if host.is_empty() {
        "worker".into()
    } else {
        host
    };
    format!("{host}-{}", std::process::id())
}
