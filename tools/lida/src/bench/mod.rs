//! `lida bench`: the distributed runtime's speed, measured in one run on this machine.
//!
//! Prints: the raw one-way latency of one Zenoh hop on loopback (ping-pong between two
//! processes over TCP, halved; back to back and after 1 ms idle), bare rings of as many
//! processes as the cycle has over Zenoh and over iceoryx2, one iceoryx2 frame (ping-pong
//! between threads, halved), the lockstep cycle with every module in its own process (`lida
//! launch`: messages over shared memory, with and without recording, next to a competing load;
//! messages over Zenoh;
//! nodes that never poll), the two-process cycle, the in-process cycle with and without recording, the
//! ratios of cycle to raw hops, and the time from launch to the first cycle. Medians of
//! alternating rounds; nothing is asserted. `--policies` measures the learning-rate policies
//! instead (see [`policies`]), `--sweep` a local sweep, `--workers` a sweep on workers, `--ssh`
//! the start-up of a launch over ssh ([`ssh`]).

use crate::defaults;
use crate::launch::CycleClock;
use anyhow::{Context, Result};
use clap::Args;
use lida_core::config::{AgentConfig, WorldConfig};
use lida_core::{RunId, SmsCycle, Stamped};
use lida_node::launcher::{LaunchObserver, LaunchOptions, launch};
use lida_node::placement::{Placement, ProcessGroup, Transport};
use lida_runtime::{Protocol, run_in_process};
use lida_transport::frames::{DEFAULT_SPIN, RawFrame};
use lida_transport::session::free_loopback_endpoint;
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

mod hops;
mod load;
mod metrics;
mod policies;
mod recording;
mod restart;
mod soak;
mod ssh;
mod sweep;
mod view;
mod workers;

use recording::LockstepRows;

/// Arguments of `lida bench`.
#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Round trips per latency measurement.
    #[arg(long, default_value_t = 2000)]
    round_trips: usize,
    /// Steps of the launched lockstep run (one trial; default: as many cycles as one paper
    /// run of 10 trials × 500 steps, long enough that start-up does not weigh).
    #[arg(long, default_value_t = 5000)]
    steps: u32,
    /// Rounds of (plain, recorded) launched runs; medians are reported.
    #[arg(long, default_value_t = 5)]
    rounds: usize,
    /// Measure only the learning-rate policies: every built-in and the script against
    /// `dynamic` in process, and the remote Python policy's cost per update.
    #[arg(long)]
    policies: bool,
    /// Measure only `lida report` on a synthetic database of 10,000 runs (20 cells × 500
    /// seeds × 10 trials): its time, and the time of the database's reading alone.
    #[arg(long)]
    report: bool,
    /// Measure only `lida sweep`: runs per second on 1 and 2 worker threads, and the share of
    /// its time spent writing results.
    #[arg(long)]
    sweep: bool,
    /// Measure only `lida sweep --workers`: runs per second on one `lida worker` and on two,
    /// over Zenoh on loopback, next to one local thread.
    #[arg(long)]
    workers: bool,
    /// Measure only restarts: a lockstep launch with and without checkpoints (their cost),
    /// and the time from a SIGKILLed SMS to the restarted run's first cycle.
    #[arg(long)]
    restart: bool,
    /// Soak instead of measuring: a recorded lockstep launch with `--restart`, about this many
    /// minutes long, in which a component drawn by a seeded stream is SIGKILLed every
    /// `--soak-every` seconds; prints restarts, cycles, the recording's completeness (every
    /// cycle once) and the processes' memory and open files at start and end. Fails if the
    /// run fails or the recording is incomplete.
    #[arg(long, value_name = "MINUTES")]
    soak: Option<f64>,
    /// With `--soak`: seconds between kills.
    #[arg(long, default_value_t = 5.0, requires = "soak")]
    soak_every: f64,
    /// With `--soak`: the seed of the choice of the component killed.
    #[arg(long, default_value_t = 1, requires = "soak")]
    soak_seed: u64,
    /// Measure only `--view`: lockstep cycles per second with a Foxglove viewer and a client
    /// attached against without, and their ratio.
    #[arg(long)]
    view: bool,
    /// Measure only what per-component metrics cost: the lockstep launch with them (and
    /// its `--metrics` page scraped once a second) against without, alternating in rounds.
    #[arg(long)]
    metrics: bool,
    /// Measure only the start-up of a launch over ssh: launch to first cycle with this
    /// placement (its `[hosts.NAME] ssh` entries) against one on this host alone. Needs
    /// `--listen` at an address the other hosts reach (`tools/bench/ssh_namespaces.sh` sets
    /// it all up in two network namespaces).
    #[arg(long, value_name = "PLACEMENT", requires = "listen")]
    ssh: Option<std::path::PathBuf>,
    /// With `--ssh`: where the launcher's embedded router listens (e.g. tcp/10.0.0.1:7447).
    #[arg(long, requires = "ssh")]
    listen: Option<String>,
    /// Internal: be a relay process of the Zenoh measurements (endpoint, input key, output key).
    #[arg(long, hide = true, num_args = 3)]
    relay: Option<Vec<String>>,
    /// Internal: be a relay process of the iceoryx2 ring (input run, output run, spin in µs).
    #[arg(long, hide = true, num_args = 3)]
    relay_shm: Option<Vec<String>>,
}

/// This bench's directory for the files it records (removed at the end).
pub(super) fn scratch_dir() -> Result<std::path::PathBuf> {
    let dir = std::env::temp_dir().join(format!("lida-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    Ok(dir)
}

pub(super) fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Microseconds of each run, for the record of the spread.
pub(super) fn list_us(v: &[f64]) -> String {
    v.iter()
        .map(|c| format!("{:.1}", c * 1e6))
        .collect::<Vec<_>>()
        .join(" ")
}

#[derive(Default)]
struct Timing {
    ready: Option<Instant>,
    clock: CycleClock,
}

impl LaunchObserver for Timing {
    fn on_ready(&mut self, _endpoint: &str, _startup: Duration) {
        self.ready = Some(Instant::now());
    }
    fn on_sms(&mut self, _cycle: &Stamped<SmsCycle>) {
        self.clock.tick();
    }
}

/// Launches `options` and returns (seconds per cycle, first cycle, ready, start).
pub(super) fn launched_cycle(options: &LaunchOptions) -> Result<(f64, Instant, Instant, Instant)> {
    let started = Instant::now();
    let mut timing = Timing::default();
    launch(options, &mut timing, &AtomicBool::new(false))?;
    let cycle = timing
        .clock
        .seconds_per_cycle()
        .context("fewer than two cycles")?;
    let first = timing.clock.first().context("no cycle")?;
    Ok((cycle, first, timing.ready.context("never ready")?, started))
}

/// The critical path of one lockstep cycle, in hops: environment → sensory memory → PAM → CSM
/// → attention → GW → PM → AS → SMS → environment (one per component of the paper's graph).
const CRITICAL_PATH_HOPS: u32 = 9;
/// Of those, the hops over Zenoh when frames go over shared memory (the first one,
/// environment → sensory memory, is an iceoryx2 frame).
const CRITICAL_PATH_ZENOH_HOPS_WITH_SHM: u32 = CRITICAL_PATH_HOPS - 1;

/// The `spin_us` of the row without polling: nodes sleep as soon as they wait.
const QUIET_SPIN_US: u64 = 0;

/// Launches `options` with `placement` `rounds` times (fresh run ids): the median seconds per
/// cycle, and every run's.
fn launched_median(
    options: &LaunchOptions,
    placement: Placement,
    rounds: usize,
) -> Result<(f64, Vec<f64>)> {
    let mut cycles = Vec::new();
    for _ in 0..rounds.max(1) {
        let fresh = LaunchOptions {
            placement: placement.clone(),
            protocol: Protocol {
                run_id: RunId::new(crate::launch::fresh_run_id()),
                ..options.protocol.clone()
            },
            listen: Some(free_loopback_endpoint()?),
            ..options.clone()
        };
        cycles.push(launched_cycle(&fresh)?.0);
    }
    Ok((median(cycles.clone()), cycles))
}

/// Runs `lida bench`.
pub fn run(args: BenchArgs) -> Result<()> {
    if let Some(r) = &args.relay {
        return hops::relay(&r[0], &r[1], &r[2]);
    }
    if let Some(r) = &args.relay_shm {
        let spin = Duration::from_micros(r[2].parse().context("--relay-shm spin")?);
        return hops::relay_shm(&r[0], &r[1], spin);
    }
    if args.policies {
        return policies::run(&defaults::Configs::default());
    }
    if args.report {
        return report_bench();
    }
    if args.sweep || args.workers {
        let dir = scratch_dir()?;
        let configs = defaults::Configs::default();
        let result = if args.sweep {
            sweep::run(&configs, &dir)
        } else {
            workers::run(&configs, &dir)
        };
        let _ = std::fs::remove_dir_all(&dir);
        return result;
    }
    if let Some(minutes) = args.soak {
        return soak_bench(minutes, &args);
    }
    if args.restart {
        let configs = defaults::Configs::default();
        let agent = configs.resolve(&defaults::condition("dynamic"))?;
        let world = configs.resolve(&defaults::world())?;
        let dir = scratch_dir()?;
        let result = restart::run(&agent, &world, &dir, args.rounds);
        let _ = std::fs::remove_dir_all(&dir);
        return result;
    }
    if let (Some(placement), Some(listen)) = (&args.ssh, &args.listen) {
        let configs = defaults::Configs::default();
        let agent = configs.resolve(&defaults::condition("dynamic"))?;
        let world = configs.resolve(&defaults::world())?;
        let options = lockstep_options(&agent, &world, 20)?;
        return ssh::run(&options, placement, listen, args.rounds);
    }
    if args.metrics {
        let configs = defaults::Configs::default();
        let agent = configs.resolve(&defaults::condition("dynamic"))?;
        let world = configs.resolve(&defaults::world())?;
        return metrics::run(&lockstep_options(&agent, &world, args.steps)?, args.rounds);
    }
    if args.view {
        let configs = defaults::Configs::default();
        let agent = configs.resolve(&defaults::condition("dynamic"))?;
        let world = configs.resolve(&defaults::world())?;
        return view::run(&lockstep_options(&agent, &world, args.steps)?, args.rounds);
    }
    let hops = Hops::measure(args.round_trips)?;

    // Held until the bench ends: the launched nodes read the built-in configs from it.
    let configs = defaults::Configs::default();
    let (agent, world) = (
        configs.resolve(&defaults::condition("dynamic"))?,
        configs.resolve(&defaults::world())?,
    );
    let options = lockstep_options(&agent, &world, args.steps)?;
    let lockstep = recording::lockstep_and_recording(&options, args.steps, args.rounds)?;
    let dir = scratch_dir()?;
    let placements = OtherPlacements::measure(&options, args.rounds)?;

    let (agent_cfg, world_cfg) = configs.load_pair(&agent, &world)?;
    in_process_rows(
        &agent_cfg.config,
        &world_cfg.config,
        &options.protocol,
        &dir,
    )?;
    let _ = std::fs::remove_dir_all(&dir);
    print_ratios(&hops, &lockstep, &placements);
    Ok(())
}

/// `lida bench --soak MINUTES` of the dynamic agent in the paper's arena.
fn soak_bench(minutes: f64, args: &BenchArgs) -> Result<()> {
    let configs = defaults::Configs::default();
    let agent = configs.resolve(&defaults::condition("dynamic"))?;
    let world = configs.resolve(&defaults::world())?;
    let dir = scratch_dir()?;
    let plan = soak::SoakPlan {
        minutes,
        every: args.soak_every,
        seed: args.soak_seed,
    };
    let result = soak::run(&agent, &world, &dir, &plan);
    let _ = std::fs::remove_dir_all(&dir);
    result
}

/// `lida bench --report`: `lida report` on 10,000 synthetic runs, median of 3.
fn report_bench() -> Result<()> {
    let dir = scratch_dir()?;
    let (cells, seeds) = (20, 500);
    lida_report::synthetic::write(&dir.join("results.sqlite"), cells, seeds, 1)
        .context("writing the synthetic database")?;
    let mut times = Vec::new();
    for _ in 0..3 {
        let started = Instant::now();
        lida_report::report(&dir, &lida_report::Options::default())?;
        times.push(started.elapsed().as_secs_f64());
    }
    let started = Instant::now();
    lida_report::db::read(&dir.join("results.sqlite"))?;
    let read = started.elapsed().as_secs_f64();
    println!(
        "lida report, {} runs ({cells} cells × {seeds} seeds × 10 trials), 10,000 resamples: \
         {:.2} s (median of 3: {}; goal < 5 s); reading the database: {read:.2} s",
        cells * seeds,
        median(times.clone()),
        times
            .iter()
            .map(|t| format!("{t:.2}"))
            .collect::<Vec<_>>()
            .join(" ")
    );
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}

/// The raw transport's prices, without any LIDA code (seconds).
struct Hops {
    /// Processes of the lockstep cycle, and so of the rings.
    processes: usize,
    /// One Zenoh hop, one way, back to back.
    zenoh: f64,
    /// One round of the bare Zenoh ring.
    bare_ring: f64,
    /// One round of the iceoryx2 ring, relays waiting as the nodes do by default.
    shm_ring: f64,
    /// The same, relays sleeping at once.
    sleeping_ring: f64,
    /// One iceoryx2 frame, one way.
    shm: f64,
}

impl Hops {
    /// Measures the hops and rings (`round_trips` per measurement) and prints their rows.
    fn measure(round_trips: usize) -> Result<Self> {
        let back_to_back = |count| hops::Rounds {
            count,
            pause: Duration::ZERO,
        };
        let zenoh = hops::ring(1, back_to_back(round_trips)).context("zenoh hop")? / 2.0;
        println!(
            "zenoh one-way hop, 64 B, two processes    {:>9.1} µs",
            zenoh * 1e6
        );
        // In the lockstep ring each process waits about a cycle between its inputs; a hop after
        // such a pause costs more than one in a tight ping-pong (caches, idle CPUs).
        let after_pause = hops::Rounds {
            count: round_trips / 4,
            pause: Duration::from_millis(1),
        };
        let idle_hop = hops::ring(1, after_pause).context("zenoh hop after a pause")? / 2.0;
        println!(
            "zenoh one-way hop after 1 ms idle         {:>9.1} µs",
            idle_hop * 1e6
        );
        // The lockstep cycle's shape without any LIDA code: as many processes in a ring, each
        // relaying at once.
        let processes = lida_config::default_graph().config.instances.len();
        let bare_ring =
            hops::ring(processes - 1, back_to_back(round_trips / 2)).context("zenoh ring")?;
        println!(
            "zenoh ring of {processes} processes, one round      {:>9.1} µs",
            bare_ring * 1e6
        );
        // As the nodes wait by default (polling 100 µs, then sleeping), and sleeping at once.
        let shm_ring = hops::ring_shm(processes - 1, back_to_back(round_trips / 2), DEFAULT_SPIN)
            .context("iceoryx2 ring")?;
        println!(
            "iceoryx2 ring of {processes} processes, one round   {:>9.1} µs",
            shm_ring * 1e6
        );
        let sleeping_ring = hops::ring_shm(
            processes - 1,
            back_to_back(round_trips / 2),
            Duration::from_micros(QUIET_SPIN_US),
        )
        .context("iceoryx2 ring without polling")?;
        println!(
            "the same, sleeping at once (spin 0)         {:>9.1} µs",
            sleeping_ring * 1e6
        );
        let shm = hops::iceoryx2_hop(round_trips).context("iceoryx2 hop")?;
        println!(
            "iceoryx2 one-way frame ({} B)             {:>9.1} µs",
            std::mem::size_of::<RawFrame>(),
            shm * 1e6
        );
        Ok(Self {
            processes,
            zenoh,
            bare_ring,
            shm_ring,
            sleeping_ring,
            shm,
        })
    }
}

/// The launched lockstep run every row starts from: the default graph, one process per
/// component, one trial of `steps` steps.
fn lockstep_options(agent: &Path, world: &Path, steps: u32) -> Result<LaunchOptions> {
    let protocol = Protocol {
        run_id: RunId::new(crate::launch::fresh_run_id()),
        trials: 1,
        steps,
        ..Protocol::default()
    };
    let graph = Arc::new(lida_config::default_graph().config);
    Ok(LaunchOptions {
        agent: std::path::absolute(agent)?,
        world: std::path::absolute(world)?,
        graph: graph.clone(),
        graph_file: None,
        placement: Placement::one_per_component(&graph),
        protocol,
        listen: Some(free_loopback_endpoint()?),
        connect: None,
        record: None,
        view: None,
        exe: std::env::current_exe()?,
        ready_timeout: Duration::from_secs(30),
        stall_timeout: lida_node::launcher::DEFAULT_STALL_TIMEOUT,
        node_cpus: None,
        in_process: false,
        zenoh_config: None,
        peer_timeout: lida_node::launcher::DEFAULT_PEER_TIMEOUT,
        restart: Default::default(),
        metrics: Default::default(),
    })
}

/// The same lockstep in other placements (median seconds per cycle, and every run's).
struct OtherPlacements {
    /// Messages between processes over Zenoh (the path between hosts).
    zenoh_messages: (f64, Vec<f64>),
    /// Nodes that sleep as soon as they wait.
    quiet: (f64, Vec<f64>),
}

impl OtherPlacements {
    /// Launches `options` in each placement (`rounds` times; the agent in one process once)
    /// and prints their rows.
    fn measure(options: &LaunchOptions, rounds: usize) -> Result<Self> {
        let graph = &options.graph;
        // The same lockstep, other placements: messages between processes over Zenoh (the path
        // between hosts), nodes that sleep as soon as they wait, the agent in one process.
        let zenoh_messages = launched_median(
            options,
            Placement::one_per_component(graph).with(|p| p.messages = Some(Transport::Zenoh)),
            rounds,
        )?;
        println!(
            "lockstep cycle, 9 processes, Zenoh messages {:>9.1} µs  ({:.0} cycles/s; runs: {})",
            zenoh_messages.0 * 1e6,
            1.0 / zenoh_messages.0,
            list_us(&zenoh_messages.1)
        );
        let quiet = launched_median(
            options,
            Placement::one_per_component(graph).with(|p| p.spin_us = Some(QUIET_SPIN_US)),
            rounds,
        )?;
        println!(
            "lockstep cycle, 9 processes, spin_us = {QUIET_SPIN_US}   {:>9.1} µs  ({:.0} cycles/s; runs: {})",
            quiet.0 * 1e6,
            1.0 / quiet.0,
            list_us(&quiet.1)
        );
        let grouped = Placement::one_per_component(graph).with(|p| {
            p.processes = vec![
                ProcessGroup {
                    components: graph.names().take(1).map(str::to_owned).collect(),
                    host: "local".into(),
                },
                ProcessGroup {
                    components: graph.names().skip(1).map(str::to_owned).collect(),
                    host: "local".into(),
                },
            ]
        });
        let (grouped_cycle, _) = launched_median(options, grouped, 1)?;
        println!(
            "lockstep cycle, 2 processes (env | agent)   {:>9.1} µs  ({:.0} cycles/s)",
            grouped_cycle * 1e6,
            1.0 / grouped_cycle
        );
        Ok(Self {
            zenoh_messages,
            quiet,
        })
    }
}

/// The in-process cycle's rows: plain and recorded runs of `protocol` alternate (five of
/// each, recordings in `dir`) and medians compare.
fn in_process_rows(
    agent: &AgentConfig,
    world: &WorldConfig,
    protocol: &Protocol,
    dir: &Path,
) -> Result<()> {
    let (mut plain_in, mut recorded_in, mut rates) = (Vec::new(), Vec::new(), Vec::new());
    for round in 0..5 {
        let t = Instant::now();
        let report = run_in_process(agent, world, protocol, &mut ())?;
        let cycles = (report.steps_run + 1) as f64;
        plain_in.push(t.elapsed().as_secs_f64() / cycles);
        let path = dir.join(format!("run-{round}.mcap"));
        let mut recorder =
            lida_record::BackgroundRecorder::create(&path, &lida_record::RunInfo::default())?;
        let t = Instant::now();
        run_in_process(agent, world, protocol, &mut recorder)?;
        // The file is complete only once the writer has caught up: that time counts.
        let messages = recorder.finish()?;
        let took = t.elapsed().as_secs_f64();
        recorded_in.push(took / cycles);
        rates.push(messages as f64 / took);
        let _ = std::fs::remove_file(path);
    }
    let (in_process, recorded_in_process) = (median(plain_in.clone()), median(recorded_in.clone()));
    println!(
        "in-process cycle                            {:>9.1} µs  (runs: {})",
        in_process * 1e6,
        list_us(&plain_in)
    );
    println!(
        "in-process cycle, recording                 {:>9.1} µs  ({:+.1}%; {:.0} messages/s written; runs: {})",
        recorded_in_process * 1e6,
        (recorded_in_process / in_process - 1.0) * 100.0,
        median(rates),
        list_us(&recorded_in)
    );
    Ok(())
}

/// The closing rows: the lockstep cycle against the raw hops and rings it is made of, and the
/// time from launch to the first cycle.
fn print_ratios(hops: &Hops, lockstep: &LockstepRows, placements: &OtherPlacements) {
    let Hops {
        processes,
        zenoh,
        bare_ring,
        shm_ring,
        sleeping_ring,
        shm,
    } = *hops;
    let LockstepRows {
        cycle,
        first,
        ready,
        started,
    } = *lockstep;
    let (zenoh_messages, quiet) = (&placements.zenoh_messages, &placements.quiet);
    // On one host every hop of the critical path is shared memory: the ratio divides
    // by the Zenoh price anyway, and the bare iceoryx2 ring says what LIDA costs over its
    // transport. With messages over Zenoh, the first hop is an iceoryx2 frame, the other
    // eight Zenoh messages.
    println!(
        "cycle / ({CRITICAL_PATH_HOPS} hops × zenoh hop)                {:>9.2}   (goal ≤ 1.5; the hops are shared memory here)",
        cycle / (f64::from(CRITICAL_PATH_HOPS) * zenoh)
    );
    println!(
        "cycle / iceoryx2 ring of {processes} processes        {:>9.2}   (LIDA's cost over its transport)",
        cycle / shm_ring
    );
    println!(
        "spin_us = {QUIET_SPIN_US}: cycle / ring sleeping at once     {:>9.2}",
        quiet.0 / sleeping_ring
    );
    let zenoh_hops = CRITICAL_PATH_ZENOH_HOPS_WITH_SHM;
    println!(
        "Zenoh messages: cycle / ({zenoh_hops} zenoh + 1 iox2)  {:>9.2}   (the issue's ratio on the Zenoh path)",
        zenoh_messages.0 / (f64::from(zenoh_hops) * zenoh + shm)
    );
    println!(
        "Zenoh messages: cycle / bare zenoh ring     {:>9.2}   (LIDA's cost over Zenoh)",
        zenoh_messages.0 / bare_ring
    );
    println!(
        "launch to first cycle                       {:>9.1} ms  (goal < 1000; components up after {:.1} ms)",
        (first - started).as_secs_f64() * 1e3,
        (ready - started).as_secs_f64() * 1e3
    );
}
