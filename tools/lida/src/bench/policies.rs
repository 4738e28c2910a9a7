//! `lida bench --policies`: what a learning-rate policy costs, all in one run, on the paper's
//! protocol (seed 3, 10 trials × 500 steps, the dynamic agent with its policy swapped):
//!
//! 1. the in-process protocol with every built-in at its defaults (constant at β = 0.5), and
//!    with `policies/dynamic.rhai`, against the built-in `dynamic`: seconds per reward update,
//!    and the ratio (goals: every built-in ≤ 1.1×, the script ≤ 1.3×);
//! 2. the remote Python policy (`tools/policies/dynamic_policy.py`): the same run with the
//!    built-in components as nodes around an embedded router, with the server asked at every
//!    update, against that runtime with the built-in `dynamic`; the difference per update is
//!    the remote policy's cost (a query round trip to Python and back).
//!
//! Rounds are interleaved (one run of every agent per round) and medians reported, so a change
//! in the machine's load hits all alike. Nothing is asserted.

use super::median;
use crate::defaults::Configs;
use anyhow::{Context, Result};
use lida_core::config::{AgentConfig, LearningRateConfig, WorldConfig};
use lida_core::{RewardEvent, RunId, Stamp};
use lida_node::launcher::{LaunchOptions, launch};
use lida_node::placement::Placement;
use lida_runtime::{Observer, Protocol, run_in_process};
use lida_sms::policy::BUILTINS;
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// Rounds of in-process runs.
const ROUNDS: usize = 7;
/// Rounds of runs on the bus (each a few seconds).
const BUS_ROUNDS: usize = 3;

fn protocol() -> Protocol {
    Protocol {
        run_id: RunId::new("bench-policies"),
        seed: 3,
        trials: 10,
        steps: 500,
        ..Protocol::default()
    }
}

#[derive(Default)]
struct Updates(u64);

impl Observer for Updates {
    fn on_reward(&mut self, _: &Stamp, event: &RewardEvent) {
        self.0 += u64::from(event.update.is_some());
    }
}

/// `agent` with `policy` at its defaults (constant at β = 0.5).
fn with_policy(agent: &AgentConfig, policy: &str) -> AgentConfig {
    let mut agent = agent.clone();
    let params = (policy == "constant").then(|| ("beta".to_owned(), 0.5));
    agent.sms.learning_rate = Some(LearningRateConfig {
        params: params.into_iter().collect(),
        ..LearningRateConfig::named(policy)
    });
    agent
}

/// Seconds per update of each agent's in-process protocol: medians of interleaved rounds.
fn in_process_per_update(
    agents: &[(String, AgentConfig)],
    world: &WorldConfig,
) -> Result<Vec<f64>> {
    let mut updates = Vec::with_capacity(agents.len());
    for (_, agent) in agents {
        let mut count = Updates::default();
        run_in_process(agent, world, &protocol(), &mut count)?;
        updates.push(count.0.max(1) as f64);
    }
    let mut times = vec![Vec::new(); agents.len()];
    for _ in 0..ROUNDS {
        for (i, (_, agent)) in agents.iter().enumerate() {
            let started = Instant::now();
            run_in_process(agent, world, &protocol(), &mut ())?;
            times[i].push(started.elapsed().as_secs_f64() / updates[i]);
        }
    }
    Ok(times.into_iter().map(median).collect())
}

/// Seconds per update of a run with the built-in components as nodes in this process around
/// an embedded router, the graph's externals started as processes.
fn on_the_bus(agent: &Path, world: &Path, graph_file: Option<&Path>) -> Result<f64> {
    let graph = Arc::new(lida_config::graph_or_default(graph_file)?.config);
    let protocol = protocol();
    let options = LaunchOptions {
        agent: std::path::absolute(agent)?,
        world: std::path::absolute(world)?,
        graph: graph.clone(),
        graph_file: graph_file.map(std::path::absolute).transpose()?,
        placement: Placement::single_process(&graph),
        protocol: Protocol {
            run_id: RunId::new(crate::launch::fresh_run_id()),
            ..protocol.clone()
        },
        listen: Some(lida_transport::session::free_loopback_endpoint()?),
        connect: None,
        record: None,
        view: None,
        exe: std::env::current_exe()?,
        ready_timeout: std::time::Duration::from_secs(30),
        stall_timeout: lida_node::launcher::DEFAULT_STALL_TIMEOUT,
        node_cpus: None,
        in_process: true,
        zenoh_config: None,
        peer_timeout: lida_node::launcher::DEFAULT_PEER_TIMEOUT,
        restart: Default::default(),
        metrics: Default::default(),
    };
    let started = Instant::now();
    let launched = launch(&options, &mut (), &AtomicBool::new(false))?;
    let updates = launched.report.reward_updates.max(1) as f64;
    Ok(started.elapsed().as_secs_f64() / updates)
}

/// Runs the policy benchmarks and prints their rows.
pub fn run(configs: &Configs) -> Result<()> {
    let (agent_file, world_file) = (
        configs.resolve(&crate::defaults::condition("dynamic"))?,
        configs.resolve(&crate::defaults::world())?,
    );
    let script_file = configs.resolve(Path::new("agent_configs/dynamic_script.toml"))?;
    let (agent, world) = configs.load_pair(&agent_file, &world_file)?;
    let script = configs.load_agent(&script_file)?;
    let mut agents: Vec<(String, AgentConfig)> = BUILTINS
        .iter()
        .map(|(info, _)| (info.name.to_owned(), with_policy(&agent.config, info.name)))
        .collect();
    agents.push(("script (dynamic.rhai)".into(), script.config));
    let per_update = in_process_per_update(&agents, &world.config)?;
    let dynamic = agents
        .iter()
        .position(|(name, _)| name == "dynamic")
        .map(|i| per_update[i])
        .context("dynamic is built in")?;
    println!("learning-rate policies: the in-process protocol (10 × 500), per reward update");
    for ((name, _), t) in agents.iter().zip(&per_update) {
        println!(
            "  {name:<24} {:>8.2} µs   {:>5.2}× dynamic",
            t * 1e6,
            t / dynamic
        );
    }
    let remote_file = configs.resolve(Path::new("agent_configs/dynamic_remote.toml"))?;
    // The server is a file of the checkout (not built in): run the bench from one.
    let graph = Path::new("agent_configs/graphs/python_policy.toml").to_path_buf();
    anyhow::ensure!(
        graph.exists(),
        "{} not found: run `lida bench --policies` from a checkout of lida",
        graph.display()
    );
    let (mut builtin, mut remote) = (Vec::new(), Vec::new());
    for _ in 0..BUS_ROUNDS {
        builtin.push(on_the_bus(&agent_file, &world_file, None)?);
        remote.push(on_the_bus(&remote_file, &world_file, Some(&graph))?);
    }
    let (builtin, remote) = (median(builtin), median(remote));
    println!("the remote Python policy (nodes in one process around an embedded router):");
    println!(
        "  built-in dynamic         {:>8.1} µs per update",
        builtin * 1e6
    );
    println!(
        "  remote (Python server)   {:>8.1} µs per update",
        remote * 1e6
    );
    println!(
        "  cost of the remote policy {:>7.1} µs per update",
        (remote - builtin) * 1e6
    );
    Ok(())
}
