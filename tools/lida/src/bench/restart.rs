//! `lida bench --restart`: what restarts cost, in one run. Rounds alternate a launched
//! lockstep run (10 trials × 500 steps, one process per component) without checkpoints and
//! the same run keeping them (`--state-dir`: every stateful component and the environment
//! publish a checkpoint at each trial's start, the launcher writes it atomically), and
//! in-process runs without and with a state directory (`lida run --state-dir`); the median of
//! the paired runs' ratios of seconds per cycle is checkpointing's cost. Then runs with `--restart`
//! whose SMS is SIGKILLed mid-run: the time from the kill to the first cycle of the restarted
//! run (every node restarted, the state put back).

use super::{lockstep_options, median};
use crate::launch::CycleClock;
use anyhow::{Context, Result};
use lida_core::{RunId, SmsCycle, Stamped};
use lida_node::launcher::{LaunchObserver, LaunchOptions, RestartOptions, launch};
use lida_runtime::{
    CheckpointHook, CheckpointWriter, Protocol, RunControl, StateDir, run_in_process_controlled,
};
use lida_transport::session::free_loopback_endpoint;
use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// Cycles per trial × trials of the measured runs.
const TRIALS: u32 = 10;
const STEPS: u32 = 500;

/// Runs `lida bench --restart` with `rounds` rounds.
pub fn run(agent: &Path, world: &Path, dir: &Path, rounds: usize) -> Result<()> {
    let mut base = lockstep_options(agent, world, STEPS)?;
    base.protocol.trials = TRIALS;
    let fresh = |restart: RestartOptions| -> Result<LaunchOptions> {
        Ok(LaunchOptions {
            protocol: Protocol {
                run_id: RunId::new(crate::launch::fresh_run_id()),
                ..base.protocol.clone()
            },
            listen: Some(free_loopback_endpoint()?),
            restart,
            ..base.clone()
        })
    };
    let (mut plain, mut kept, mut ratios) = (Vec::new(), Vec::new(), Vec::new());
    for round in 0..rounds.max(1) {
        let state = RestartOptions {
            state_dir: Some(dir.join(format!("state-{round}"))),
            ..RestartOptions::default()
        };
        // Alternate which goes first, so a drift of the machine weighs on both alike.
        let (p, k) = if round % 2 == 0 {
            let p = cycle_of(&fresh(RestartOptions::default())?)?;
            (p, cycle_of(&fresh(state)?)?)
        } else {
            let k = cycle_of(&fresh(state)?)?;
            (cycle_of(&fresh(RestartOptions::default())?)?, k)
        };
        plain.push(p);
        kept.push(k);
        ratios.push(k / p);
    }
    print_cost("launched lockstep", &plain, &kept, &ratios);
    let (plain, kept, ratios) = in_process(agent, world, dir, rounds)?;
    print_cost("one process (`lida run`)", &plain, &kept, &ratios);
    let mut restarts = Vec::new();
    for round in 0..rounds.max(1) {
        let options = fresh(RestartOptions {
            restart: true,
            state_dir: Some(dir.join(format!("restart-{round}"))),
            ..RestartOptions::default()
        })?;
        restarts.push(restart_time(&options)?);
    }
    println!(
        "SMS SIGKILLed to the restarted run's first cycle: {:.0} ms median (runs: {}; goal < 1 s)",
        median(restarts.clone()) * 1e3,
        restarts
            .iter()
            .map(|t| format!("{:.0}", t * 1e3))
            .collect::<Vec<_>>()
            .join(" ")
    );
    Ok(())
}

/// Prints the cost of checkpoints from paired runs: every run's µs a cycle, and the median
/// of the pairs' ratios (a pair ran back to back, so a machine that drifts over the bench
/// does not tip the ratio).
fn print_cost(what: &str, plain: &[f64], kept: &[f64], ratios: &[f64]) {
    println!(
        "{what}, {TRIALS} × {STEPS}, no checkpoints  {:>9.1} µs/cycle (runs: {})",
        median(plain.to_vec()) * 1e6,
        super::list_us(plain)
    );
    println!(
        "{what}, checkpoints kept          {:>9.1} µs/cycle (runs: {})",
        median(kept.to_vec()) * 1e6,
        super::list_us(kept)
    );
    println!(
        "{what}: checkpointing costs {:+.2}% of the cycle, median of {} paired runs (pairs: {}; goal <= 3%)",
        (median(ratios.to_vec()) - 1.0) * 100.0,
        ratios.len(),
        ratios
            .iter()
            .map(|r| format!("{:+.1}%", (r - 1.0) * 100.0))
            .collect::<Vec<_>>()
            .join(" ")
    );
}

/// Paired in-process runs of the agent without and with a state directory, as `lida run
/// --state-dir` keeps it (checkpoints written by a [`CheckpointWriter`]): seconds per cycle
/// of each, and each pair's ratio.
fn in_process(agent: &Path, world: &Path, dir: &Path, rounds: usize) -> Result<Runs> {
    let agent = lida_config::load_agent(agent)?.config;
    let world = lida_config::load_world(world)?.config;
    let protocol = Protocol {
        trials: TRIALS,
        steps: STEPS,
        ..Protocol::default()
    };
    let once = |state: Option<StateDir>| -> Result<f64> {
        let start = Instant::now();
        let writer = state.map(CheckpointWriter::spawn);
        let mut save = |checkpoint, _: &mut ()| {
            if let Some(writer) = &writer {
                writer.send(checkpoint);
            }
            Ok(())
        };
        let control = RunControl {
            resume: None,
            checkpoints: writer
                .is_some()
                .then_some(&mut save as CheckpointHook<'_, ()>),
        };
        run_in_process_controlled(&agent, &world, &protocol, &mut (), control)?;
        if let Some(writer) = writer {
            writer.finish()?;
        }
        Ok(start.elapsed().as_secs_f64() / f64::from(TRIALS * STEPS))
    };
    let (mut plain, mut kept, mut ratios) = (Vec::new(), Vec::new(), Vec::new());
    for round in 0..rounds.max(1) * 4 {
        let state = StateDir::create(&dir.join(format!("in-process-{round}")))?;
        let (p, k) = if round % 2 == 0 {
            let p = once(None)?;
            (p, once(Some(state))?)
        } else {
            let k = once(Some(state))?;
            (once(None)?, k)
        };
        plain.push(p);
        kept.push(k);
        ratios.push(k / p);
    }
    Ok((plain, kept, ratios))
}

/// Seconds per cycle without and with checkpoints, and their paired ratios.
type Runs = (Vec<f64>, Vec<f64>, Vec<f64>);

/// Seconds per cycle of a launch.
fn cycle_of(options: &LaunchOptions) -> Result<f64> {
    let mut clock = Clock(CycleClock::default());
    launch(options, &mut clock, &AtomicBool::new(false))?;
    clock.0.seconds_per_cycle().context("fewer than two cycles")
}

struct Clock(CycleClock);

impl LaunchObserver for Clock {
    fn on_sms(&mut self, _cycle: &Stamped<SmsCycle>) {
        self.0.tick();
    }
}

/// Kills the SMS of a `--restart` launch in the middle of its third trial; seconds from the
/// kill to the first SMS output after the restart.
fn restart_time(options: &LaunchOptions) -> Result<f64> {
    let mut killer = Killer {
        run: options.protocol.run_id.as_str().to_owned(),
        at: 2 * (u64::from(STEPS) + 1) + u64::from(STEPS) / 2,
        outputs: 0,
        killed: None,
        rewound: false,
        first_after: None,
    };
    launch(options, &mut killer, &AtomicBool::new(false))?;
    let killed = killer.killed.context("the SMS was never killed")?;
    let first = killer.first_after.context("no cycle after the restart")?;
    Ok((first - killed).as_secs_f64())
}

/// Kills the SMS after `at` outputs, and notes when the first output after the rewind came.
struct Killer {
    run: String,
    at: u64,
    outputs: u64,
    killed: Option<Instant>,
    rewound: bool,
    first_after: Option<Instant>,
}

impl LaunchObserver for Killer {
    fn on_sms(&mut self, _cycle: &Stamped<SmsCycle>) {
        self.outputs += 1;
        if self.rewound && self.first_after.is_none() {
            self.first_after = Some(Instant::now());
        }
        if self.outputs == self.at
            && self.killed.is_none()
            && let Some(pid) = sms_node(&self.run)
        {
            // SAFETY: kill(2) with a pid this bench's launch started; no memory involved.
            unsafe { libc::kill(pid as i32, libc::SIGKILL) };
            self.killed = Some(Instant::now());
        }
    }

    fn rewind(&mut self, _trial: u32, _trace_len: Option<u64>) {
        self.rewound = true;
    }
}

/// The pid of run `run`'s SMS node process.
fn sms_node(run: &str) -> Option<u32> {
    std::fs::read_dir("/proc")
        .ok()?
        .flatten()
        .find_map(|entry| {
            let pid: u32 = entry.file_name().to_str()?.parse().ok()?;
            let cmd = std::fs::read(entry.path().join("cmdline")).ok()?;
            let args: Vec<&[u8]> = cmd.split(|b| *b == 0).collect();
            let ours = args.len() > 2 && args[1] == b"node" && args[2] == b"sms";
            (ours && args.contains(&run.as_bytes())).then_some(pid)
        })
}
