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
//! 5. for each built-in learning-rate policy (defaults) against `dynamic`: the whole
//!    in-process run per reward update (10 × 500 steps; each policy learns its own way, so the
//!    physics differs a little too), and the policy alone per update, replaying the updates of
//!    one dynamic run through it (goal: every built-in ≤ 1.1 × dynamic's run time per update).
//!
//! Each figure is the median of several repetitions; nothing here is asserted.

use lida_core::config::LearningRateConfig;
use lida_core::config::{AgentConfig, WorldConfig};
use lida_core::{MotorCommand, RewardEvent, RewardUpdate, Stamp};
use lida_environment::World;
use lida_runtime::run::run_with;
use lida_runtime::{BuildContext, Executor, Observer, Protocol};
use lida_sms::policy::BUILTINS;
use lida_sms::{ErrorMemory, PolicyRegistry, UpdateContext};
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
    let policies = PolicyRegistry::with_builtins();
    let ctx = BuildContext::new(agent, world, protocol.seed, &policies).expect("context");
    let graph = lida_config::default_graph().config;
    let executor = Executor::new(&graph, &ctx).expect("modules");
    let mut w = World::new(world).expect("world");
    let start = Instant::now();
    run_with(executor, &mut w, protocol, observer).expect("run");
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
    policies(&agent, &world, &protocol);
}

#[derive(Default)]
struct Updates(Vec<RewardUpdate>);

impl Observer for Updates {
    fn on_reward(&mut self, _: &Stamp, event: &RewardEvent) {
        self.0.extend(event.update.clone());
    }
}

/// `agent` with the built-in `policy` at its defaults (`constant` at β = 0.5).
fn with_policy(agent: &AgentConfig, policy: &str) -> AgentConfig {
    let mut agent = agent.clone();
    let params = (policy == "constant").then(|| ("beta".to_owned(), 0.5));
    agent.sms.learning_rate = Some(LearningRateConfig {
        params: params.into_iter().collect(),
        ..LearningRateConfig::named(policy)
    });
    agent
}

/// Seconds per reward update of a whole run, for each agent. Repetitions are interleaved
/// (one run of every agent per round), so a change in the machine's load hits all alike.
fn runs_per_update(agents: &[AgentConfig], world: &WorldConfig, protocol: &Protocol) -> Vec<f64> {
    let counts: Vec<f64> = agents
        .iter()
        .map(|a| {
            let mut updates = Updates::default();
            run_protocol(a, world, protocol, &mut updates);
            updates.0.len() as f64
        })
        .collect();
    let mut times = vec![Vec::new(); agents.len()];
    for _ in 0..REPETITIONS {
        for (i, a) in agents.iter().enumerate() {
            times[i].push(run_protocol(a, world, protocol, &mut ()) / counts[i]);
        }
    }
    times.into_iter().map(median).collect()
}

/// Seconds per update of `policy` alone, over the updates of a recorded run (one instance
/// per FSM, as in the SMS). Contexts are built before the clock starts.
fn policy_per_update<'a>(config: &LearningRateConfig, updates: &'a [RewardUpdate]) -> f64 {
    const PASSES: usize = 20;
    let registry = PolicyRegistry::with_builtins();
    let mut fsms: Vec<&'a str> = Vec::new();
    let mut commands: Vec<&'a str> = Vec::new();
    let index = |names: &mut Vec<&'a str>, name: &'a str| {
        names.iter().position(|n| *n == name).unwrap_or_else(|| {
            names.push(name);
            names.len() - 1
        })
    };
    let contexts: Vec<(usize, UpdateContext<'a>)> = updates
        .iter()
        .map(|u| {
            let command = index(&mut commands, &u.command) as u64;
            let ctx = UpdateContext {
                fsm: &u.fsm,
                state: u.state,
                command: &u.command,
                entry: u.state * 16 + command,
                reward: u.reward,
                q_before: u.q_before,
                max_next_q: u.max_next_q,
                gamma: 0.9,
                delta: u.delta,
                fsm_memory: ErrorMemory::default(),
                entry_memory: ErrorMemory::default(),
                visits: u.visits,
                trial: u.trial,
                step: u.step,
                x: 1.0,
                x_norm_sq: 1.0,
            };
            (index(&mut fsms, &u.fsm), ctx)
        })
        .collect();
    let times = (0..REPETITIONS).map(|_| {
        let mut elapsed = 0.0;
        for _ in 0..PASSES {
            let mut policies: Vec<_> = (0..fsms.len())
                .map(|_| registry.build(config).expect("policy"))
                .collect();
            let start = Instant::now();
            for (fsm, ctx) in &contexts {
                let _ = std::hint::black_box(policies[*fsm].rate(ctx));
            }
            elapsed += start.elapsed().as_secs_f64();
        }
        elapsed / (PASSES * contexts.len()) as f64
    });
    median(times.collect())
}

/// Row 5: each built-in against `dynamic`.
fn policies(agent: &AgentConfig, world: &WorldConfig, protocol: &Protocol) {
    let mut recorded = Updates::default();
    run_protocol(agent, world, protocol, &mut recorded);
    let agents: Vec<AgentConfig> = BUILTINS
        .iter()
        .map(|(info, _)| with_policy(agent, info.name))
        .collect();
    let runs = runs_per_update(&agents, world, protocol);
    let alone: Vec<f64> = agents
        .iter()
        .map(|a| policy_per_update(a.sms.learning_rate.as_ref().unwrap(), &recorded.0))
        .collect();
    let base = BUILTINS
        .iter()
        .position(|(info, _)| info.name == "dynamic")
        .unwrap_or(0);
    println!(
        "learning-rate policies (defaults), per reward update; ratios against dynamic (goal ≤ 1.1):"
    );
    for (i, (info, _)) in BUILTINS.iter().enumerate() {
        println!(
            "  {:<16} run {:>7.2} µs/update ({:.3}×)   policy alone {:>6.1} ns/update ({:.2}×)",
            info.name,
            runs[i] * 1e6,
            runs[i] / runs[base],
            alone[i] * 1e9,
            alone[i] / alone[base]
        );
    }
}
