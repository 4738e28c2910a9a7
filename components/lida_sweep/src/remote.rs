//! What travels between `lida sweep --workers` and `lida worker`: a [`Job`] (one cell and seed,
//! with the cell's merged agent and world configs, so a worker needs no files) and the
//! worker's [`Reply`]s (accepted, then done with the run's outcome, or failed). The transport
//! is the `lida` command's; this module only defines the messages and runs a job.
//!
//! A worker checks the config hash of what it received against the job's: a worker built from
//! other config structs (another version of lida) would run another agent, and says so rather
//! than return other numbers. JSON carries every f64 exactly, so a job's outcome is the outcome
//! of the same run in process, bit for bit.

use crate::PreparedCell;
use crate::measure::{RunOutcome, RunPlan, run_graph};
use lida_core::config::{AgentConfig, WorldConfig};
use lida_graph::Graph;
use serde::{Deserialize, Serialize};

/// One run handed to a worker.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Job {
    /// The sweep's id (where the replies go).
    pub sweep: String,
    /// The cell's number.
    pub cell: u32,
    /// The cell's label (for messages).
    pub label: String,
    /// The seed.
    pub seed: u64,
    /// The protocol.
    pub plan: RunPlan,
    /// The cell's agent, overrides applied.
    pub agent: AgentConfig,
    /// The cell's world, overrides applied.
    pub world: WorldConfig,
    /// The cell's graph as a self-contained graph file, when it names one (none: the
    /// paper's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub graph: Option<String>,
    /// [`crate::config_hash_of`] agent, world (and graph), as the sweep computed it.
    pub config_hash: String,
}

/// What a worker says about a job.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Reply {
    /// The worker's id.
    pub worker: String,
    /// The job's cell.
    pub cell: u32,
    /// The job's seed.
    pub seed: u64,
    /// What became of it.
    pub status: Status,
}

/// The state of a job at a worker.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Received; it runs when a slot is free.
    Accepted,
    /// Run: its outcome.
    Done(Box<RunOutcome>),
    /// Not run, or the run failed: why.
    Failed(String),
}

impl Job {
    /// The job of running `cell` for `seed` under `plan`, for sweep `sweep`.
    pub fn new(sweep: &str, cell: &PreparedCell, seed: u64, plan: RunPlan) -> Self {
        Self {
            sweep: sweep.to_owned(),
            cell: cell.spec.cell,
            label: cell.spec.label.clone(),
            seed,
            plan,
            agent: cell.agent.clone(),
            world: cell.world.clone(),
            graph: cell.graph_text(),
            config_hash: cell.config_hash.clone(),
        }
    }

    /// Runs the job (after checking its configs' hash) and gives the worker's reply.
    pub fn run(&self, worker: &str) -> Reply {
        let status = match self.check() {
            Err(why) => Status::Failed(why),
            Ok(graph) => {
                match run_graph(
                    &self.agent,
                    &self.world,
                    graph.as_ref(),
                    self.plan,
                    self.cell,
                    self.seed,
                ) {
                    Ok(outcome) => Status::Done(Box::new(outcome)),
                    Err(e) => Status::Failed(e.to_string()),
                }
            }
        };
        self.reply(worker, status)
    }

    /// A reply of `worker` about this job.
    pub fn reply(&self, worker: &str, status: Status) -> Reply {
        Reply {
            worker: worker.to_owned(),
            cell: self.cell,
            seed: self.seed,
            status,
        }
    }

    /// Refuses configs that do not hash to the job's hash; the job's graph, parsed.
    fn check(&self) -> Result<Option<Graph>, String> {
        let graph = self
            .graph
            .as_ref()
            .map(|text| {
                let source = lida_config::SourceFile {
                    path: format!("cell `{}`'s graph", self.label).into(),
                    text: text.clone(),
                };
                lida_config::parse_graph(source).map(|g| g.config)
            })
            .transpose()
            .map_err(|e| e.to_string())?;
        let hash = crate::config_hash_of(&self.agent, &self.world, graph.as_ref());
        if hash == self.config_hash {
            Ok(graph)
        } else {
            Err(format!(
                "the configs received hash to {hash}, the sweep's to {}: this worker's lida \
                 reads configs differently (run the same lida build everywhere)",
                self.config_hash
            ))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_job_whose_configs_changed_on_the_way_fails_naming_both_hashes() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let agent = lida_config::load_agent(root.join("agent_configs/dynamic.toml"))
            .unwrap()
            .config;
        let world = lida_config::load_world(root.join("world_configs/paper_arena.toml"))
            .unwrap()
            .config;
        let plan = RunPlan {
            trials: 1,
            steps: 20,
            sample_every: 10,
        };
        let mut job = Job {
            sweep: "s".into(),
            cell: 3,
            label: "c".into(),
            seed: 4,
            plan,
            config_hash: crate::config_hash(&agent, &world),
            agent,
            world,
            graph: None,
        };
        let wire: Job = serde_json::from_slice(&serde_json::to_vec(&job).unwrap()).unwrap();
        let Status::Done(outcome) = wire.run("w").status else {
            panic!("the job runs")
        };
        let direct = crate::run_one(&job.agent, &job.world, plan, 3, 4).unwrap();
        assert_eq!(outcome.report, direct.report);
        assert_eq!(outcome.fsm, direct.fsm);
        job.agent.sms.initial_q += 1.0;
        let reply = job.run("w");
        assert_eq!((reply.worker.as_str(), reply.cell, reply.seed), ("w", 3, 4));
        let Status::Failed(why) = reply.status else {
            panic!("a changed config fails")
        };
        assert!(why.contains(&job.config_hash), "{why}");
    }
}
