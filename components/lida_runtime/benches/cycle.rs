//! Cycle benchmark: `cargo bench -p lida_runtime --bench cycle`.
//!
//! Measures, in one run, on the paper's arena with the dynamic agent:
//! 1. the bare world step with sensing (`World::sense` + `World::apply`, replaying the commands
//!    an agent issued, so that the physics does the same work);
//! 2. the full in-process cognitive cycle (sense, every LIDA module, apply);
//! 3. their ratio (goal: at most 1.5);
//! 4. the whole paper protocol for one seed: six conditions × 10 trials × 500 steps, in
//!    sequence and in parallel on every core (goal: under 1 s).
//!
//! Each figure is the median of several repetitions; nothing here is asserted.

use lida_config::AgentModules;
use lida_core::config::{AgentConfig, WorldConfig};
use lida_core::{MotorCommand, Stamp};
use lida_environment::World;
use lida_runtime::run::run_with;
use lida_runtime::{CognitiveCycle, Observer, Protocol};
use std::path::PathBuf;
use std::time::Instant;

const REPETITIONS: usize = 7;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn configs(condition: &str) -> (AgentConfig, WorldConfig) {
    let world =
        lida_config::load_world(root().join("world_configs/paper_arena.toml")).expect("world");
    let agent = lida_config::load_agent(root().join(format!("agent_configs/{condition}.toml")))
        .expect("agent");
    lida_config::validate_agent(&agent, &world.config).expect("valid agent");
    (agent.config, world.config)
}

#[derive(Default)]
struct Commands(Vec<usize>);

impl Observer for Commands {
    fn on_command(&mut self, command: &MotorCommand) {
        self.0.push(command.command);
    }
}

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs[xs.len() / 2]
}

fn run_protocol(
    agent: &AgentConfig,
    world: &WorldConfig,
    protocol: &Protocol,
    observer: &mut impl Observer,
) -> f64 {
    let modules = AgentModules::build(agent, world, protocol.seed).expect("modules");
    let mut w = World::new(world).expect("world");
    let start = Instant::now();
    run_with(CognitiveCycle::new(modules), &mut w, protocol, observer).expect("run");
    start.elapsed().as_secs_f64()
}

fn main() {
    let (agent, world) = configs("dynamic");
    let protocol = Protocol::default();
    let steps = u64::from(protocol.trials) * u64::from(protocol.steps);
    let mut commands = Commands::default();
    run_protocol(&agent, &world, &protocol, &mut commands);

    let bare: Vec<f64> = (0..REPETITIONS)
        .map(|_| {
            let mut w = World::new(&world).expect("world");
            let start = Instant::now();
            for trial in commands.0.chunks(protocol.steps as usize) {
                w.reset();
                for &c in trial {
                    std::hint::black_box(w.sense(Stamp::default()));
                    w.apply(c).expect("command");
                }
                std::hint::black_box(w.sense(Stamp::default()));
            }
            start.elapsed().as_secs_f64()
        })
        .collect();
    let full: Vec<f64> = (0..REPETITIONS)
        .map(|_| run_protocol(&agent, &world, &protocol, &mut ()))
        .collect();
    let (bare, full) = (median(bare) / steps as f64, median(full) / steps as f64);
    println!("bare world step with sensing   {:>8.2} µs/step", bare * 1e6);
    println!(
        "full in-process cognitive cycle {:>7.2} µs/step",
        full * 1e6
    );
    println!(
        "ratio full / bare               {:>8.3}  (goal ≤ 1.5)",
        full / bare
    );

    let all: Vec<(AgentConfig, WorldConfig)> = lida_experiment::PAPER_TABLE1
        .iter()
        .map(|(c, _)| configs(c))
        .collect();
    let sequential = median(
        (0..REPETITIONS)
            .map(|_| {
                all.iter()
                    .map(|(a, w)| run_protocol(a, w, &protocol, &mut ()))
                    .sum()
            })
            .collect(),
    );
    let cores = std::thread::available_parallelism().map_or(1, usize::from);
    let parallel = median(
        (0..REPETITIONS)
            .map(|_| {
                let start = Instant::now();
                std::thread::scope(|s| {
                    for chunk in all.chunks(all.len().div_ceil(cores)) {
                        s.spawn(|| {
                            chunk.iter().for_each(|(a, w)| {
                                run_protocol(a, w, &protocol, &mut ());
                            })
                        });
                    }
                });
                start.elapsed().as_secs_f64()
            })
            .collect(),
    );
    println!(
        "paper protocol, one seed (6 × 10 × 500 steps): {sequential:.3} s sequential, {parallel:.3} s on {cores} cores (goal < 1 s)"
    );
}
