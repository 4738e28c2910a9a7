//! `lida bench --soak MINUTES`: a recorded lockstep launch with `--restart` (one process per
//! component, trials of [`STEPS`] steps, as many trials as fill about MINUTES at the speed a
//! short calibration launch measured) in which a component chosen by a seeded stream is
//! SIGKILLed every few seconds while the run makes progress. It prints the kills, the
//! restarts (rewinds the launcher reported), the cycles the SMS produced, the recording's
//! completeness (the MCAP read back with the `mcap` crate: every cycle of every output port of
//! the graph once, no more, no less) and each process's resident memory and open files
//! (`/proc/PID/status` `VmRSS`, `/proc/PID/fd`) at the start and at the end. It exits non-zero
//! if the run fails or the recording is not complete.
//!
//! `--restart` needs lockstep (the launcher refuses free-run with checkpoints), so the soak is
//! a lockstep run; it runs freely in the sense that nothing waits for the killer.

mod procs;
mod recording;

use super::lockstep_options;
use anyhow::{Context, Result, bail};
use lida_core::{RunId, SmsCycle, Stamped};
use lida_node::launcher::{LaunchObserver, LaunchOptions, RestartOptions, launch};
use lida_runtime::Protocol;
use lida_transport::session::free_loopback_endpoint;
use procs::Sample;
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// Steps per trial: short trials, so that a kill (which rewinds to its trial's start) costs
/// little of the run.
pub const STEPS: u32 = 100;

/// A run that makes no cycle for this long is stalled: the soak stops it and fails.
const STALL: Duration = Duration::from_secs(90);

/// What a soak is asked to do.
#[derive(Clone, Debug)]
pub struct SoakPlan {
    /// About how long the run lasts, in minutes.
    pub minutes: f64,
    /// Seconds between kills.
    pub every: f64,
    /// The seed of the stream that picks the component to kill.
    pub seed: u64,
}

/// Runs the soak of `agent` in `world`, its files in `dir`; prints its figures.
pub fn run(agent: &Path, world: &Path, dir: &Path, plan: &SoakPlan) -> Result<()> {
    let mut base = lockstep_options(agent, world, STEPS)?;
    let fresh = |base: &LaunchOptions, trials: u32| -> Result<LaunchOptions> {
        Ok(LaunchOptions {
            protocol: Protocol {
                run_id: RunId::new(crate::launch::fresh_run_id()),
                trials,
                ..base.protocol.clone()
            },
            listen: Some(free_loopback_endpoint()?),
            ..base.clone()
        })
    };
    // Calibration: two trials undisturbed, unrecorded, for the speed of a cycle.
    let cycle = super::launched_cycle(&fresh(&base, 2)?)?.0;
    let trial_s = cycle * f64::from(STEPS + 1);
    // A kill costs a restart (about a second) and half a trial redone: leave room for them.
    let overhead = (1.0 + trial_s / 2.0) / plan.every.max(trial_s).max(0.1);
    let trials = ((plan.minutes * 60.0) / (trial_s * (1.0 + overhead))).max(2.0) as u32;
    println!(
        "soak: {:.1} µs a cycle undisturbed; {trials} trials × {STEPS} steps, a kill every {} s (seed {})",
        cycle * 1e6,
        plan.every,
        plan.seed
    );
    let record = dir.join("soak.mcap");
    base.record = Some(record.clone());
    base.restart = RestartOptions {
        restart: true,
        max_restarts: u32::MAX,
        state_dir: Some(dir.join("soak-state")),
        resume: None,
    };
    let options = fresh(&base, trials)?;
    println!("soak: run {}", options.protocol.run_id.as_str());
    let outcome = soak(&options, plan)?;
    outcome.print();
    let complete = recording::completeness(&record, &options)?;
    complete.print();
    if outcome.stalled.is_some() {
        bail!("the soak's run stalled (see above)");
    }
    if !complete.is_complete() {
        bail!("the recording of the soak is not complete (see above)");
    }
    Ok(())
}

/// What the soak's launch did.
struct Outcome {
    seconds: f64,
    cycles: u64,
    rewinds: u64,
    kills: Vec<(f64, String)>,
    first: Option<Sample>,
    last: Option<Sample>,
    stalled: Option<(f64, String)>,
    recording_lost: bool,
}

/// Launches `options` with the killer running beside it.
fn soak(options: &LaunchOptions, plan: &SoakPlan) -> Result<Outcome> {
    let cycles = Arc::new(AtomicU64::new(0));
    let trial = Arc::new(AtomicU32::new(0));
    let rewinds = Arc::new(AtomicU64::new(0));
    let done = Arc::new(AtomicBool::new(false));
    let stop = Arc::new(AtomicBool::new(false));
    let components: Vec<String> = options.graph.names().map(str::to_owned).collect();
    let killer = Killer {
        run: options.protocol.run_id.as_str().to_owned(),
        components,
        every: Duration::from_secs_f64(plan.every.max(0.1)),
        rng: plan.seed,
        cycles: cycles.clone(),
        trial: trial.clone(),
        last_trial: options.protocol.trials.saturating_sub(1),
        done: done.clone(),
        stop: stop.clone(),
    };
    let started = Instant::now();
    let thread = std::thread::spawn(move || killer.run());
    let mut observer = Counter {
        cycles: cycles.clone(),
        trial,
        rewinds: rewinds.clone(),
    };
    let result = launch(options, &mut observer, &stop);
    done.store(true, Ordering::Relaxed);
    let log = thread
        .join()
        .map_err(|_| anyhow::anyhow!("the killer panicked"))?;
    // A stalled run was stopped by the soak: its launch's error is that.
    let recording_lost = match result {
        Ok(launched) => launched.recording_lost,
        Err(e) if log.stalled.is_some() => {
            println!("soak: the stopped launch said: {e}");
            true
        }
        Err(e) => return Err(e).context("the soak's launch failed"),
    };
    Ok(Outcome {
        seconds: started.elapsed().as_secs_f64(),
        cycles: cycles.load(Ordering::Relaxed),
        rewinds: rewinds.load(Ordering::Relaxed),
        kills: log.kills,
        first: log.first,
        last: log.last,
        stalled: log.stalled,
        recording_lost,
    })
}

impl Outcome {
    fn print(&self) {
        println!(
            "soak: {:.1} s; {} SIGKILLs, {} restarts (rewinds); {} SMS cycles ({:.0} cycles/s); recorder died: {}",
            self.seconds,
            self.kills.len(),
            self.rewinds,
            self.cycles,
            self.cycles as f64 / self.seconds,
            self.recording_lost
        );
        let mut killed = std::collections::BTreeMap::<&str, u32>::new();
        for (_, component) in &self.kills {
            *killed.entry(component).or_default() += 1;
        }
        let killed: Vec<String> = killed.iter().map(|(c, n)| format!("{c} {n}")).collect();
        println!("soak: killed {}", killed.join(", "));
        if let Some((at, last)) = &self.stalled {
            println!(
                "soak: STALLED: no cycle for {} s from {at:.1} s, after the SIGKILL of {last}; the soak stopped the run",
                STALL.as_secs()
            );
        }
        match (&self.first, &self.last) {
            (Some(first), Some(last)) => procs::print_change(first, last),
            _ => println!("soak: no complete sample of the run's processes"),
        }
    }
}

/// Counts the SMS's cycles and the launcher's rewinds, and notes the trial.
struct Counter {
    cycles: Arc<AtomicU64>,
    trial: Arc<AtomicU32>,
    rewinds: Arc<AtomicU64>,
}

impl LaunchObserver for Counter {
    fn on_sms(&mut self, cycle: &Stamped<SmsCycle>) {
        self.cycles.fetch_add(1, Ordering::Relaxed);
        self.trial.store(cycle.stamp.trial, Ordering::Relaxed);
    }

    fn rewind(&mut self, _trial: u32, _trace_len: Option<u64>) {
        self.rewinds.fetch_add(1, Ordering::Relaxed);
    }
}

/// The killer's thread: every `every`, samples the run's processes and, if the run got past
/// the trial of the last kill and is not in its last trial (whose end a kill could race),
/// SIGKILLs a component drawn from its seeded stream.
struct Killer {
    run: String,
    components: Vec<String>,
    every: Duration,
    rng: u64,
    cycles: Arc<AtomicU64>,
    trial: Arc<AtomicU32>,
    last_trial: u32,
    done: Arc<AtomicBool>,
    /// Set to stop a stalled run.
    stop: Arc<AtomicBool>,
}

/// What the killer did and saw.
struct KillLog {
    kills: Vec<(f64, String)>,
    first: Option<Sample>,
    last: Option<Sample>,
    /// When the run stopped making cycles, and the component killed last.
    stalled: Option<(f64, String)>,
}

impl Killer {
    fn run(mut self) -> KillLog {
        let started = Instant::now();
        let mut log = KillLog {
            kills: Vec::new(),
            first: None,
            last: None,
            stalled: None,
        };
        let mut progress = (0, Instant::now());
        // The trial of the last kill: the next waits until the run got past it, so that a
        // machine too slow for a trial between kills still makes progress.
        let mut trial_at_kill = None;
        while self.sleep() {
            let cycles = self.cycles.load(Ordering::Relaxed);
            let trial = self.trial.load(Ordering::Relaxed);
            if cycles != progress.0 {
                progress = (cycles, Instant::now());
            } else if progress.1.elapsed() > STALL {
                let at = (progress.1 - started).as_secs_f64();
                let last = log.kills.last().map_or("nothing".into(), |k| k.1.clone());
                log.stalled = Some((at, last));
                self.stop.store(true, Ordering::Relaxed);
                break;
            }
            if cycles == 0 {
                continue;
            }
            let sample = procs::sample(&self.run, &self.components);
            if sample.is_complete(&self.components) {
                log.first.get_or_insert_with(|| sample.clone());
                log.last = Some(sample.clone());
            }
            if trial_at_kill.is_some_and(|t| trial <= t) || trial >= self.last_trial {
                continue; // not past the last kill's trial yet, or finishing
            }
            let component = self.components
                [(splitmix64(&mut self.rng) as usize) % self.components.len()]
            .clone();
            if let Some(pid) = sample.pid_of(&component) {
                // SAFETY: kill(2) on a pid of this soak's run, found by its command line.
                unsafe { libc::kill(pid as i32, libc::SIGKILL) };
                let at = started.elapsed().as_secs_f64();
                println!("soak: {at:.1} s: SIGKILL {component} (trial {trial}, {cycles} cycles)");
                log.kills.push((at, component));
                trial_at_kill = Some(trial);
            }
        }
        log
    }

    /// Sleeps one interval in short slices; false once the run is done.
    fn sleep(&self) -> bool {
        let until = Instant::now() + self.every;
        while Instant::now() < until {
            if self.done.load(Ordering::Relaxed) {
                return false;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        !self.done.load(Ordering::Relaxed)
    }
}

/// SplitMix64 (Steele, Lea & Flood 2014): the seeded stream of the killer's choices.
fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}
