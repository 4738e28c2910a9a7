//! `lida sweep FILE --connect E --workers`: the sweep's runs handed to `lida worker`s over
//! Zenoh, each run's rows written (one transaction) as its outcome returns.
//!
//! Workers are found by their liveliness tokens (`lida/sweep/worker/<worker>/<slots>`, with
//! history, so workers started before the sweep count). Each live worker gets jobs on its own
//! key (`lida/sweep/job/<worker>`) up to its slots; runs are handed out in grid order, the next
//! one as a slot frees. Replies (accepted, done, failed) come on `lida/sweep/result/<sweep>`,
//! the key of this sweep alone. Puts, not queries: a query's default consolidation would
//! collapse replies on one key and its default timeout (10 s) is shorter than long runs.
//!
//! A worker whose token disappears (killed, disconnected) loses only its runs in flight: they
//! go back to the front of the queue, for the next free slot of any worker. A job a worker has
//! not acknowledged within [`ACK_TIMEOUT`] goes back too. A run done twice (a late reply) is
//! written once; runs are deterministic, so either copy is the same.

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use lida_sweep::remote::{Job, Reply, Status};
use lida_sweep::{PreparedCell, ResultsDb, RunPlan};
use lida_transport::{SessionOptions, keys};
use std::collections::{BTreeMap, HashMap, VecDeque};
use std::path::PathBuf;
use std::sync::mpsc;
use std::time::{Duration, Instant};
use zenoh::sample::SampleKind;
use zenoh::{Session, Wait};

/// How long a worker may take to acknowledge a job before it goes to another.
pub(crate) const ACK_TIMEOUT: Duration = Duration::from_secs(10);

/// Where the workers are and how long to wait for one.
#[derive(Clone, Debug)]
pub(crate) struct Pool {
    /// Zenoh endpoints to connect to (the router the workers connect to).
    pub connect: Vec<String>,
    /// A Zenoh JSON5 config file to start from.
    pub zenoh_config: Option<PathBuf>,
    /// The sweep stops with an error after this long without any live worker.
    pub wait: Duration,
}

/// What arrives from the bus.
enum Event {
    /// A worker's token appeared (its id, its slots).
    Up(String, usize),
    /// A worker's token disappeared.
    Down(String),
    /// A reply of a worker.
    Reply(Reply),
}

/// A live worker.
struct Worker {
    slots: usize,
    /// Its runs in flight (task index → sent when, acknowledged).
    in_flight: BTreeMap<usize, (Instant, bool)>,
}

/// The state of a sweep on workers.
struct Dispatch<'a> {
    tasks: &'a [(&'a PreparedCell, u64)],
    plan: RunPlan,
    sweep: String,
    index: HashMap<(u32, u64), usize>,
    pending: VecDeque<usize>,
    done: Vec<bool>,
    left: usize,
    workers: BTreeMap<String, Worker>,
    /// Runs written per worker.
    by_worker: BTreeMap<String, u64>,
    progress: ProgressBar,
}

/// Runs `tasks` on the workers of `pool`, writing each run to `db` as it returns; what each
/// worker did, one line.
pub(crate) fn run_on_workers(
    tasks: &[(&PreparedCell, u64)],
    plan: RunPlan,
    db: &mut ResultsDb,
    pool: &Pool,
) -> Result<String> {
    let options = SessionOptions {
        config_file: pool.zenoh_config.clone(),
        config_text: None,
        ..SessionOptions::client(pool.connect.clone())
    };
    let session = lida_transport::open(&options)?;
    let sweep = crate::launch::fresh_run_id();
    let (tx, rx) = mpsc::channel();
    let _subscribers = subscribe(&session, &sweep, tx)?;
    let progress = ProgressBar::new(tasks.len() as u64).with_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} runs ({eta} left) {msg}",
        )
        .context("progress bar template")?,
    );
    let mut dispatch = Dispatch {
        tasks,
        plan,
        sweep,
        index: tasks
            .iter()
            .enumerate()
            .map(|(k, (cell, seed))| ((cell.spec.cell, *seed), k))
            .collect(),
        pending: (0..tasks.len()).collect(),
        done: vec![false; tasks.len()],
        left: tasks.len(),
        workers: BTreeMap::new(),
        by_worker: BTreeMap::new(),
        progress,
    };
    let result = dispatch.drive(&session, &rx, db, pool);
    dispatch.progress.finish_and_clear();
    result?;
    let counts: Vec<String> = dispatch
        .by_worker
        .iter()
        .map(|(w, n)| format!("`{w}` {n}"))
        .collect();
    Ok(format!("runs per worker: {}", counts.join(", ")))
}

/// The sweep's subscribers: the workers' tokens and the replies to this sweep.
fn subscribe(
    session: &Session,
    sweep: &str,
    tx: mpsc::Sender<Event>,
) -> Result<Vec<zenoh::pubsub::Subscriber<()>>> {
    let results = keys::sweep_results(sweep);
    let replies = tx.clone();
    let on_reply = session
        .declare_subscriber(&results)
        .callback(move |sample| {
            let key = sample.key_expr().as_str();
            match lida_transport::decode::<Reply>(key, &sample.payload().to_bytes()) {
                Ok(reply) => {
                    let _ = replies.send(Event::Reply(reply));
                }
                Err(e) => tracing::warn!("{e}"),
            }
        })
        .wait()
        .map_err(|e| lida_transport::TransportError::declare("subscriber", &results, e))?;
    let on_worker = session
        .liveliness()
        .declare_subscriber(keys::ALL_WORKERS)
        .history(true)
        .callback(move |sample| {
            let Some((worker, slots)) = keys::parse_worker_alive(sample.key_expr().as_str()) else {
                return;
            };
            let _ = tx.send(match sample.kind() {
                SampleKind::Put => Event::Up(worker.to_owned(), slots),
                SampleKind::Delete => Event::Down(worker.to_owned()),
            });
        })
        .wait()
        .map_err(|e| {
            lida_transport::TransportError::declare("liveliness subscriber", keys::ALL_WORKERS, e)
        })?;
    Ok(vec![on_reply, on_worker])
}

impl Dispatch<'_> {
    /// Hands out runs and takes in replies until every run is written.
    fn drive(
        &mut self,
        session: &Session,
        rx: &mpsc::Receiver<Event>,
        db: &mut ResultsDb,
        pool: &Pool,
    ) -> Result<()> {
        let mut alone_since = Instant::now();
        while self.left > 0 {
            self.hand_out(session)?;
            match rx.recv_timeout(Duration::from_millis(100)) {
                Ok(Event::Up(worker, slots)) => {
                    self.workers.entry(worker).or_insert(Worker {
                        slots,
                        in_flight: BTreeMap::new(),
                    });
                }
                Ok(Event::Down(worker)) => self.lost(&worker),
                Ok(Event::Reply(reply)) => self.take(reply, db)?,
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => bail!("the Zenoh session ended"),
            }
            self.unacknowledged();
            if !self.workers.is_empty() {
                alone_since = Instant::now();
            } else if alone_since.elapsed() > pool.wait {
                bail!(
                    "no live worker on {} for {} s ({} runs left; start `lida worker --connect \
                     {}` and run the sweep again: it resumes)",
                    pool.connect.join(", "),
                    pool.wait.as_secs(),
                    self.left,
                    pool.connect.join(" --connect ")
                );
            }
        }
        Ok(())
    }

    /// Gives each live worker runs until its slots are full or none is left.
    fn hand_out(&mut self, session: &Session) -> Result<()> {
        for (name, worker) in &mut self.workers {
            while worker.in_flight.len() < worker.slots {
                let Some(k) = self.pending.pop_front() else {
                    return Ok(());
                };
                let (cell, seed) = self.tasks[k];
                let job = Job::new(&self.sweep, cell, seed, self.plan);
                let key = keys::worker_jobs(name);
                session
                    .put(&key, lida_transport::encode(&job))
                    .congestion_control(zenoh::qos::CongestionControl::Block)
                    .wait()
                    .map_err(|e| anyhow::anyhow!("cannot put a job on `{key}`: {e}"))?;
                worker.in_flight.insert(k, (Instant::now(), false));
            }
        }
        Ok(())
    }

    /// A worker is gone: its runs in flight go back to the front of the queue.
    fn lost(&mut self, name: &str) {
        let Some(worker) = self.workers.remove(name) else {
            return;
        };
        let back: Vec<usize> = worker
            .in_flight
            .into_keys()
            .filter(|&k| !self.done[k])
            .collect();
        self.progress.suspend(|| {
            eprintln!(
                "worker `{name}` is gone: its {} run(s) in flight go to the other workers",
                back.len()
            );
        });
        for k in back.into_iter().rev() {
            self.pending.push_front(k);
        }
    }

    /// Jobs not acknowledged in time go back to the queue.
    fn unacknowledged(&mut self) {
        for (name, worker) in &mut self.workers {
            let late: Vec<usize> = worker
                .in_flight
                .iter()
                .filter(|(_, (sent, acked))| !acked && sent.elapsed() > ACK_TIMEOUT)
                .map(|(&k, _)| k)
                .collect();
            for k in late.into_iter().rev() {
                worker.in_flight.remove(&k);
                self.progress.suspend(|| {
                    eprintln!(
                        "worker `{name}` did not acknowledge a run in {} s: handing it out again",
                        ACK_TIMEOUT.as_secs()
                    );
                });
                self.pending.push_front(k);
            }
        }
    }

    /// A worker's reply: noted, written, or the sweep's error.
    fn take(&mut self, reply: Reply, db: &mut ResultsDb) -> Result<()> {
        let Some(&k) = self.index.get(&(reply.cell, reply.seed)) else {
            return Ok(()); // not a run of this sweep's
        };
        let (cell, seed) = self.tasks[k];
        if self.done[k] {
            return Ok(()); // a late copy: written already
        }
        match reply.status {
            Status::Accepted => {
                if let Some(w) = self.workers.get_mut(&reply.worker)
                    && let Some(sent) = w.in_flight.get_mut(&k)
                {
                    sent.1 = true;
                }
            }
            Status::Failed(why) => bail!(
                "worker `{}`: cell `{}` seed {seed}: {why}",
                reply.worker,
                cell.spec.label
            ),
            Status::Done(outcome) => {
                for w in self.workers.values_mut() {
                    w.in_flight.remove(&k);
                }
                self.pending.retain(|&p| p != k);
                db.write_run(cell.spec.cell, seed, self.plan, &outcome)
                    .with_context(|| format!("writing cell `{}` seed {seed}", cell.spec.label))?;
                self.done[k] = true;
                self.left -= 1;
                *self.by_worker.entry(reply.worker).or_default() += 1;
                self.progress.inc(1);
            }
        }
        Ok(())
    }
}
