//! `lida bench`: the distributed runtime's speed, measured in one run on this machine.
//!
//! Prints: the raw one-way latency of one Zenoh hop on loopback (ping-pong between two peer
//! processes over TCP, halved), of one iceoryx2 frame (ping-pong over two frame services,
//! halved), the lockstep cycle with every module in its own process (`lida launch`), the
//! in-process cycle, the ratio cycle / (hops on the critical path × raw hop), and the time
//! from launch to the first cycle. Medians; nothing is asserted.

use crate::defaults;
use anyhow::{Context, Result, anyhow};
use clap::Args;
use lida_core::{RunId, SmsCycle};
use lida_node::graph::{CRITICAL_PATH_HOPS, CRITICAL_PATH_ZENOH_HOPS_WITH_SHM};
use lida_node::launcher::{LaunchObserver, LaunchOptions, launch};
use lida_node::placement::{Placement, ProcessGroup};
use lida_runtime::{Protocol, run_in_process};
use lida_transport::frames::{FramePublisher, FrameSubscriber, RawFrame};
use lida_transport::session::free_loopback_endpoint;
use lida_transport::{Mode, SessionOptions};
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};
use zenoh::Wait;

/// Arguments of `lida bench`.
#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Round trips per latency measurement.
    #[arg(long, default_value_t = 2000)]
    round_trips: usize,
    /// Steps of the launched lockstep run (one trial).
    #[arg(long, default_value_t = 3000)]
    steps: u32,
    /// Rounds of (plain, recorded) launched runs; medians are reported.
    #[arg(long, default_value_t = 3)]
    rounds: usize,
    /// Internal: be the echo process of the Zenoh hop measurement (endpoint, key prefix).
    #[arg(long, hide = true, num_args = 2)]
    echo: Option<Vec<String>>,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Microseconds of each run, for the record of the spread.
fn list_us(v: &[f64]) -> String {
    v.iter()
        .map(|c| format!("{:.1}", c * 1e6))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The echo side of the hop measurement, in its own process: every `<prefix>/ping` comes
/// back on `<prefix>/pong`, until `<prefix>/stop`.
fn echo(endpoint: &str, prefix: &str) -> Result<()> {
    let session = lida_transport::open(&SessionOptions::peer(vec![endpoint.to_owned()]))?;
    let pong = session
        .declare_publisher(format!("{prefix}/pong"))
        .express(true)
        .wait()
        .map_err(|e| anyhow!("{e}"))?;
    let _echo = session
        .declare_subscriber(format!("{prefix}/ping"))
        .callback(move |s| {
            let _ = pong.put(s.payload().clone()).wait();
        })
        .wait()
        .map_err(|e| anyhow!("{e}"))?;
    let stop = session
        .declare_subscriber(format!("{prefix}/stop"))
        .wait()
        .map_err(|e| anyhow!("{e}"))?;
    let _ = stop.recv_timeout(Duration::from_secs(120));
    Ok(())
}

/// One Zenoh hop between two processes: ping-pong with an echo child, halved.
fn zenoh_hop(round_trips: usize) -> Result<f64> {
    let endpoint = free_loopback_endpoint()?;
    let a = lida_transport::open(&SessionOptions {
        mode: Mode::Peer,
        listen: vec![endpoint.clone()],
        connect: vec![],
        config_file: None,
    })?;
    let prefix = format!("bench/{}", crate::launch::fresh_run_id());
    let mut child = std::process::Command::new(std::env::current_exe()?)
        .args(["bench", "--echo", &endpoint, &prefix])
        .spawn()
        .context("starting the echo process")?;
    let result = hop_round_trips(&a, &prefix, round_trips);
    let _ = a.put(format!("{prefix}/stop"), "").wait();
    let _ = child.wait();
    result
}

fn hop_round_trips(a: &zenoh::Session, prefix: &str, round_trips: usize) -> Result<f64> {
    let replies = a
        .declare_subscriber(format!("{prefix}/pong"))
        .wait()
        .map_err(|e| anyhow!("{e}"))?;
    let publisher = a
        .declare_publisher(format!("{prefix}/ping"))
        .express(true)
        .wait()
        .map_err(|e| anyhow!("{e}"))?;
    let payload = vec![0u8; 64];
    // Warm up until the route exists.
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        publisher
            .put(payload.clone())
            .wait()
            .map_err(|e| anyhow!("{e}"))?;
        if replies
            .recv_timeout(Duration::from_millis(50))
            .map_err(|e| anyhow!("{e}"))?
            .is_some()
        {
            break;
        }
        if Instant::now() > deadline {
            return Err(anyhow!("zenoh ping-pong never answered"));
        }
    }
    while replies.try_recv().map_err(|e| anyhow!("{e}"))?.is_some() {}
    let mut samples = Vec::with_capacity(round_trips);
    for _ in 0..round_trips {
        let t = Instant::now();
        publisher
            .put(payload.clone())
            .wait()
            .map_err(|e| anyhow!("{e}"))?;
        replies.recv().map_err(|e| anyhow!("{e}"))?;
        samples.push(t.elapsed().as_secs_f64() / 2.0);
    }
    Ok(median(samples))
}

fn iceoryx2_hop(round_trips: usize) -> Result<f64> {
    let run = crate::launch::fresh_run_id();
    let (ping_run, pong_run) = (format!("{run}-ping"), format!("{run}-pong"));
    let ping = FramePublisher::create(&ping_run)?;
    let pong_sub = FrameSubscriber::open(&pong_run)?;
    let echo = std::thread::spawn({
        let (ping_run, pong_run) = (ping_run.clone(), pong_run.clone());
        move || -> Result<()> {
            let sub = FrameSubscriber::open(&ping_run)?;
            let publisher = FramePublisher::create(&pong_run)?;
            loop {
                if let Some(f) = sub.receive_timeout(Duration::from_secs(5))? {
                    if f.step == u32::MAX {
                        return Ok(());
                    }
                    publisher.publish(&f)?;
                } else {
                    return Ok(());
                }
            }
        }
    });
    ping.wait_for_subscribers(1, Duration::from_secs(5))?;
    let mut frame = RawFrame::zeroed();
    let mut samples = Vec::with_capacity(round_trips);
    for i in 0..round_trips + 10 {
        frame.step = i as u32;
        let t = Instant::now();
        ping.publish(&frame)?;
        while pong_sub.receive_timeout(Duration::from_secs(5))?.is_none() {}
        if i >= 10 {
            samples.push(t.elapsed().as_secs_f64() / 2.0);
        }
    }
    frame.step = u32::MAX;
    ping.publish(&frame)?;
    echo.join().map_err(|_| anyhow!("echo thread panicked"))??;
    Ok(median(samples))
}

#[derive(Default)]
struct Timing {
    ready: Option<Instant>,
    first_cycle: Option<Instant>,
    last_cycle: Option<Instant>,
    cycles: u64,
}

impl LaunchObserver for Timing {
    fn on_ready(&mut self, _endpoint: &str, _startup: Duration) {
        self.ready = Some(Instant::now());
    }
    fn on_sms(&mut self, _cycle: &SmsCycle) {
        let now = Instant::now();
        self.first_cycle.get_or_insert(now);
        self.last_cycle = Some(now);
        self.cycles += 1;
    }
}

/// Launches `options` and returns (seconds per cycle, first cycle, ready, start).
fn launched_cycle(options: &LaunchOptions) -> Result<(f64, Instant, Instant, Instant)> {
    let started = Instant::now();
    let mut timing = Timing::default();
    launch(options, &mut timing, &AtomicBool::new(false))?;
    let (first, last) = (
        timing.first_cycle.context("no cycle")?,
        timing.last_cycle.context("no cycle")?,
    );
    let cycle = (last - first).as_secs_f64() / (timing.cycles.saturating_sub(1).max(1)) as f64;
    Ok((cycle, first, timing.ready.context("never ready")?, started))
}

/// Runs `lida bench`.
pub fn run(args: BenchArgs) -> Result<()> {
    if let Some(echo_args) = &args.echo {
        return echo(&echo_args[0], &echo_args[1]);
    }
    let zenoh = zenoh_hop(args.round_trips).context("zenoh hop")?;
    println!(
        "zenoh one-way hop, 64 B, two processes    {:>9.1} µs",
        zenoh * 1e6
    );
    let shm = iceoryx2_hop(args.round_trips).context("iceoryx2 hop")?;
    println!(
        "iceoryx2 one-way frame ({} B)             {:>9.1} µs",
        std::mem::size_of::<RawFrame>(),
        shm * 1e6
    );

    let (agent, world) = (defaults::condition("dynamic"), defaults::world());
    let protocol = Protocol {
        run_id: RunId::new(crate::launch::fresh_run_id()),
        trials: 1,
        steps: args.steps,
        ..Protocol::default()
    };
    let options = LaunchOptions {
        agent: std::path::absolute(&agent)?,
        world: std::path::absolute(&world)?,
        placement: Placement::one_per_component(),
        protocol: protocol.clone(),
        listen: Some(free_loopback_endpoint()?),
        connect: None,
        record: None,
        exe: std::env::current_exe()?,
        ready_timeout: Duration::from_secs(30),
    };
    // Recording's cost is a difference of a few percent between runs whose own spread is
    // larger: plain and recorded runs alternate, and the medians are compared.
    let dir = std::env::temp_dir().join(format!("lida-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let (mut plain, mut recorded, mut live_rates) = (Vec::new(), Vec::new(), Vec::new());
    let mut first_launch = None;
    for round in 0..args.rounds.max(1) {
        let fresh = |record: Option<std::path::PathBuf>| -> Result<LaunchOptions> {
            Ok(LaunchOptions {
                protocol: Protocol {
                    run_id: RunId::new(crate::launch::fresh_run_id()),
                    ..protocol.clone()
                },
                listen: Some(free_loopback_endpoint()?),
                record,
                ..options.clone()
            })
        };
        let (cycle, first, ready, started) = launched_cycle(&fresh(None)?)?;
        first_launch.get_or_insert((first, ready, started));
        plain.push(cycle);
        let path = dir.join(format!("launch-{round}.mcap"));
        let recorded_cycle = launched_cycle(&fresh(Some(path.clone()))?)?.0;
        recorded.push(recorded_cycle);
        // Messages written per second of the run: what the file holds over the run's length.
        let written = lida_record::inspect(&path)
            .map_err(|e| anyhow!(e))?
            .messages;
        live_rates.push(written as f64 / (recorded_cycle * f64::from(args.steps + 1)));
        let _ = std::fs::remove_file(path);
    }
    let (first, ready, started) = first_launch.context("no launch")?;
    let cycle = median(plain.clone());
    let recorded_cycle = median(recorded.clone());
    println!(
        "lockstep cycle, 9 processes                 {:>9.1} µs  ({:.0} cycles/s; goal ≥ 2000; runs: {})",
        cycle * 1e6,
        1.0 / cycle,
        list_us(&plain)
    );
    println!(
        "lockstep cycle, 9 processes, recording      {:>9.1} µs  (recording costs {:+.1}%; goal ≤ 5%; {:.0} messages/s written; runs: {})",
        recorded_cycle * 1e6,
        (recorded_cycle / cycle - 1.0) * 100.0,
        median(live_rates),
        list_us(&recorded)
    );
    let grouped = LaunchOptions {
        placement: Placement {
            frames: None,
            processes: vec![
                ProcessGroup {
                    components: vec!["environment".into()],
                    host: "local".into(),
                },
                ProcessGroup {
                    components: lida_node::ComponentKind::ALL[1..]
                        .iter()
                        .map(|c| c.name().to_owned())
                        .collect(),
                    host: "local".into(),
                },
            ],
        },
        protocol: Protocol {
            run_id: RunId::new(crate::launch::fresh_run_id()),
            ..protocol.clone()
        },
        listen: Some(free_loopback_endpoint()?),
        ..options.clone()
    };
    let (grouped_cycle, ..) = launched_cycle(&grouped)?;
    println!(
        "lockstep cycle, 2 processes (env | agent)   {:>9.1} µs  ({:.0} cycles/s)",
        grouped_cycle * 1e6,
        1.0 / grouped_cycle
    );

    let (agent_cfg, world_cfg) = lida_config::load_pair(&agent, &world)?;
    // In process, too, plain and recorded runs alternate (five of each) and medians compare.
    let (mut plain_in, mut recorded_in, mut rates) = (Vec::new(), Vec::new(), Vec::new());
    for round in 0..5 {
        let t = Instant::now();
        let report = run_in_process(&agent_cfg.config, &world_cfg.config, &protocol, &mut ())?;
        let cycles = (report.steps_run + 1) as f64;
        plain_in.push(t.elapsed().as_secs_f64() / cycles);
        let path = dir.join(format!("run-{round}.mcap"));
        let mut recorder =
            lida_record::BackgroundRecorder::create(&path, &lida_record::RunInfo::default())?;
        let t = Instant::now();
        run_in_process(
            &agent_cfg.config,
            &world_cfg.config,
            &protocol,
            &mut recorder,
        )?;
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
    let _ = std::fs::remove_dir_all(&dir);
    // The critical path's first hop is an iceoryx2 frame, the other eight Zenoh messages:
    // the ratio divides by what those hops cost raw, and also, as the issue words it, by
    // every hop at the Zenoh price.
    let zenoh_hops = CRITICAL_PATH_ZENOH_HOPS_WITH_SHM;
    let raw_path = f64::from(zenoh_hops) * zenoh + shm;
    println!(
        "cycle / ({zenoh_hops} zenoh hops + 1 iceoryx2 hop)         {:>9.2}   (goal ≤ 1.5)",
        cycle / raw_path
    );
    println!(
        "cycle / ({CRITICAL_PATH_HOPS} hops × zenoh hop)                 {:>9.2}",
        cycle / (f64::from(CRITICAL_PATH_HOPS) * zenoh)
    );
    println!(
        "launch to first cycle                       {:>9.1} ms  (goal < 1000; components up after {:.1} ms)",
        (first - started).as_secs_f64() * 1e3,
        (ready - started).as_secs_f64() * 1e3
    );
    Ok(())
}
