//! What travels between `lida sweep --workers` and `lida worker`: a [`Job`] (one cell and seed,
//! with the cell's merged agent and world configs, so a worker needs no files) and the
//! worker's [`Reply`]s (accepted, then done with the run's outcome, or failed). The transport
//! is the `lida` command's; this module only defines the messages and runs a job.
//!
//! A worker checks the config hash of what it received against the job's: a worker built from
//! other config structs (another version of lida) would run another agent, and says so rather
//! than return other numbers. JSON carries every f64 exactly, so a job's outcome is the outcome
//! of the same run in process, bit for bit.

use crate::measure::{RunOutcome, RunPlan, run_one};
use lida_core::config::{AgentConfig, WorldConfig};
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
    /// [`crate::config_hash`] of agent and world, as the sweep computed it.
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
    /// Runs the job (after checking its configs' hash) and gives the worker's reply.
    pub fn run(&self, worker: &str) -> Reply {
        let status = match self.check() {
            Err(why) => Status::Failed(why),
            Ok(()) => match run_one(&self.agent, &self.world, self.plan, self.cell, self.seed) {
                Ok(outcome) => Status::Done(Box::new(outcome)),
                Err(e) => Status::Failed(e.to_string()),
            },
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

    /// Refuses configs that do not hash to the job's hash.
    fn check(&self) -> Result<(), String> {
        let hash = crate::config_hash(&self.agent, &self.world);
        if hash == self.config_hash {
            Ok(())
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
        };
        let wire: Job = serde_json::from_slice(&serde_json::to_vec(&job).unwrap()).unwrap();
        let Status::Done(outcome) = wire.run("w").status else {
            panic!("the job runs")
        };
        let direct = run_one(&job.agent, &job.world, plan, 3, 4).unwrap();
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
