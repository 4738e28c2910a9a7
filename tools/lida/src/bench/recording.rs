//! The bench's lockstep rows: the 9-process cycle with and without recording, with the
//! recorder on a CPU of its own (the default) and sharing every CPU, the nodes alone on the
//! CPUs a recorded run leaves them, and the cycle next to a competing load. Recording's cost is
//! a difference of a few percent between runs whose own spread is larger: the runs of a round
//! alternate, and medians are compared.

use super::load::CompetingLoad;
use super::{launched_cycle, list_us, median};
use anyhow::{Context, Result, anyhow};
use lida_core::RunId;
use lida_node::launcher::{CpuPlan, LaunchOptions, allowed_cpus};
use lida_node::placement::{Placement, RecorderCore};
use lida_runtime::Protocol;
use lida_transport::session::free_loopback_endpoint;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The competing load's bursts: 1 ms busy in every 5 ms, about what the recorder uses.
const LOAD_BURST: Duration = Duration::from_millis(1);
const LOAD_PERIOD: Duration = Duration::from_millis(5);

/// What the other rows need from these: the plain cycle, and the first launch's timings.
pub(super) struct LockstepRows {
    /// Seconds per plain lockstep cycle (median).
    pub cycle: f64,
    /// The first launch's first cycle, its components up, and its start.
    pub first: Instant,
    pub ready: Instant,
    pub started: Instant,
}

/// Seconds per cycle of each kind of run, in launch order.
#[derive(Default)]
struct Runs {
    plain: Vec<f64>,
    recorded: Vec<f64>,
    pinned: Vec<f64>,
    shared: Vec<f64>,
    loaded: Vec<f64>,
    load_shares: Vec<f64>,
    written: Vec<f64>,
}

/// Runs `rounds` rounds of the five kinds of lockstep run of `options` (`steps` each) and
/// prints their rows.
pub(super) fn lockstep_and_recording(
    options: &LaunchOptions,
    steps: u32,
    rounds: usize,
) -> Result<LockstepRows> {
    let dir = super::scratch_dir()?;
    let plan = CpuPlan::new(&allowed_cpus(), true, true);
    let (runs, first_launch) = run_rounds(options, steps, rounds, &dir, &plan)?;
    let (first, ready, started) = first_launch.context("no launch")?;
    let cycle = median(runs.plain.clone());
    runs.print(cycle, &plan);
    Ok(LockstepRows {
        cycle,
        first,
        ready,
        started,
    })
}

/// The first launch's (first cycle, ready, start), if there was one.
type FirstLaunch = Option<(Instant, Instant, Instant)>;

/// Launches the rounds, one run of each kind per round, alternating so that drifts of the
/// machine spread over every kind alike; recordings go to `dir` and are removed at once.
fn run_rounds(
    options: &LaunchOptions,
    steps: u32,
    rounds: usize,
    dir: &Path,
    plan: &CpuPlan,
) -> Result<(Runs, FirstLaunch)> {
    let fresh = |record: Option<PathBuf>, placement: Placement, node_cpus: Option<Vec<usize>>| {
        Ok::<_, anyhow::Error>(LaunchOptions {
            protocol: Protocol {
                run_id: RunId::new(crate::launch::fresh_run_id()),
                ..options.protocol.clone()
            },
            listen: Some(free_loopback_endpoint()?),
            record,
            placement,
            node_cpus,
            ..options.clone()
        })
    };
    let own = Placement::one_per_component(&options.graph);
    let shared = Placement::one_per_component(&options.graph)
        .with(|p| p.recorder_core = Some(RecorderCore::Shared));
    let mut runs = Runs::default();
    let mut first_launch = None;
    for round in 0..rounds.max(1) {
        let (cycle, first, ready, started) = launched_cycle(&fresh(None, own.clone(), None)?)?;
        first_launch.get_or_insert((first, ready, started));
        runs.plain.push(cycle);
        let path = dir.join(format!("launch-{round}.mcap"));
        let recorded = launched_cycle(&fresh(Some(path.clone()), own.clone(), None)?)?.0;
        runs.recorded.push(recorded);
        // Messages written per second of the run: what the file holds over the run's length.
        let written = lida_record::inspect(&path)
            .map_err(|e| anyhow!(e))?
            .messages;
        runs.written
            .push(written as f64 / (recorded * f64::from(steps + 1)));
        let _ = std::fs::remove_file(&path);
        // The recorded run's nodes where it put them, without the recorder.
        runs.pinned
            .push(launched_cycle(&fresh(None, own.clone(), plan.nodes.clone())?)?.0);
        runs.shared
            .push(launched_cycle(&fresh(Some(path.clone()), shared.clone(), None)?)?.0);
        let _ = std::fs::remove_file(&path);
        // The plain run next to a load that is not LIDA's: a thread busy 1 ms in every 5.
        let load = CompetingLoad::start(LOAD_BURST, LOAD_PERIOD)?;
        runs.loaded
            .push(launched_cycle(&fresh(None, own.clone(), None)?)?.0);
        runs.load_shares.push(load.stop());
    }
    Ok((runs, first_launch))
}

/// What the median of `runs` costs against `against`, in percent.
fn cost(runs: &[f64], against: f64) -> f64 {
    (median(runs.to_vec()) / against - 1.0) * 100.0
}

impl Runs {
    /// Prints the rows, each kind against the plain `cycle`; `plan` says where a recorded
    /// run put its nodes.
    fn print(&self, cycle: f64, plan: &CpuPlan) {
        println!(
            "lockstep cycle, 9 processes (shared memory) {:>9.1} µs  ({:.0} cycles/s; goal ≥ 2000; runs: {})",
            cycle * 1e6,
            1.0 / cycle,
            list_us(&self.plain)
        );
        let pinned = median(self.pinned.clone());
        let placed = plan
            .describe()
            .unwrap_or_else(|| "one CPU: nothing pinned".into());
        let recorded = median(self.recorded.clone());
        println!(
            "lockstep cycle, 9 processes, recording      {:>9.1} µs  ({:.0} cycles/s; recording costs {:+.1}%, goal ≤ 5%; {placed}: {:+.1}% against those nodes alone; {:.0} messages/s written; runs: {})",
            recorded * 1e6,
            1.0 / recorded,
            cost(&self.recorded, cycle),
            cost(&self.recorded, pinned),
            median(self.written.clone()),
            list_us(&self.recorded)
        );
        println!(
            "  the same nodes alone, not recording       {:>9.1} µs  ({:.0} cycles/s, {:+.1}% against every CPU; runs: {})",
            pinned * 1e6,
            1.0 / pinned,
            cost(&self.pinned, cycle),
            list_us(&self.pinned)
        );
        println!(
            "  recording, recorder_core = \"shared\"       {:>9.1} µs  (recording costs {:+.1}%; runs: {})",
            median(self.shared.clone()) * 1e6,
            cost(&self.shared, cycle),
            list_us(&self.shared)
        );
        println!(
            "lockstep cycle, 9 processes, competing load {:>9.1} µs  (a thread using {:.0}% of one core in {} ms bursts costs {:+.1}%; runs: {})",
            median(self.loaded.clone()) * 1e6,
            median(self.load_shares.clone()) * 100.0,
            LOAD_BURST.as_millis(),
            cost(&self.loaded, cycle),
            list_us(&self.loaded)
        );
    }
}
