//! A run resumed from a checkpoint taken at a trial's start (through its JSON, as a state
//! directory keeps it) gives the undisturbed run's report and rewards, for the paper's
//! dynamic agent with a declared policy switch before the checkpoint and one after it.

use lida_core::config::{AgentConfig, LearningRateConfig, SwitchConfig, WorldConfig};
use lida_core::{RewardEvent, Stamp, Stamped};
use lida_runtime::{
    CheckpointWriter, Observer, PendingCheckpoint, Protocol, RunCheckpoint, RunControl, RunReport,
    StateDir, run_in_process_controlled,
};
use std::path::Path;

#[derive(Default)]
struct Rewards(Vec<Stamped<RewardEvent>>);

impl Observer for Rewards {
    fn on_reward(&mut self, stamp: &Stamp, event: &RewardEvent) {
        self.0.push(Stamped::new(stamp.clone(), event.clone()));
    }
}

fn configs() -> (AgentConfig, WorldConfig) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let (agent, world) = lida_config::load_pair(
        root.join("agent_configs/dynamic.toml"),
        root.join("world_configs/paper_arena.toml"),
    )
    .unwrap();
    let mut agent = agent.config;
    let switch = |trial, step, policy: &str, beta: Option<f64>| SwitchConfig {
        trial,
        step,
        fsm: Some("pusher".into()),
        learning_rate: LearningRateConfig {
            params: beta
                .map(|b| [("beta".to_owned(), b)].into())
                .unwrap_or_default(),
            ..LearningRateConfig::named(policy)
        },
    };
    agent.sms.switch.push(switch(1, 40, "kalman", None));
    agent.sms.switch.push(switch(2, 10, "constant", Some(0.3)));
    (agent, world.config)
}

fn protocol() -> Protocol {
    Protocol {
        seed: 5,
        trials: 3,
        steps: 120,
        sample_every: 20,
        ..Protocol::default()
    }
}

fn run(control: RunControl<'_, Rewards>) -> (RunReport, Vec<Stamped<RewardEvent>>) {
    let (agent, world) = configs();
    let mut rewards = Rewards::default();
    let report = run_in_process_controlled(&agent, &world, &protocol(), &mut rewards, control)
        .expect("the run");
    (report, rewards.0)
}

#[test]
fn a_run_resumed_at_any_trial_start_equals_the_undisturbed_run() {
    let mut saved: Vec<RunCheckpoint> = Vec::new();
    let mut keep = |c: PendingCheckpoint, _: &mut Rewards| {
        saved.push(c.build()?);
        Ok(())
    };
    let (report, rewards) = run(RunControl {
        resume: None,
        checkpoints: Some(&mut keep),
    });
    assert_eq!(saved.len(), 3, "one checkpoint per trial");
    assert_eq!(
        run(RunControl::default()),
        (report.clone(), rewards.clone())
    );
    let dir = tempfile::tempdir().unwrap();
    let state = StateDir::create(dir.path()).unwrap();
    // The writer of `lida run --state-dir`, fed every checkpoint at once, leaves the last one.
    let writer = CheckpointWriter::spawn(state.clone());
    for checkpoint in &saved {
        writer.send(checkpoint.clone());
    }
    writer.finish().unwrap();
    assert_eq!(state.load().unwrap().as_ref(), saved.last());
    for checkpoint in saved.into_iter().skip(1) {
        let trial = checkpoint.trial();
        state.save(&checkpoint).unwrap();
        let loaded = state.load().unwrap().unwrap();
        assert_eq!(loaded, checkpoint, "the JSON round trip is exact");
        let (resumed, tail) = run(RunControl {
            resume: Some(loaded),
            checkpoints: None,
        });
        assert_eq!(resumed, report, "resumed at trial {trial}");
        let expected: Vec<_> = rewards
            .iter()
            .filter(|e| e.stamp.trial >= trial)
            .cloned()
            .collect();
        assert!(!expected.is_empty());
        assert_eq!(tail, expected, "rewards from trial {trial}");
    }
}

#[test]
fn a_checkpoint_of_another_agent_is_refused_naming_the_sms() {
    let mut saved = Vec::new();
    let mut keep = |c: PendingCheckpoint, _: &mut Rewards| {
        saved.push(c.build()?);
        Ok(())
    };
    run(RunControl {
        resume: None,
        checkpoints: Some(&mut keep),
    });
    let mut bad = saved.pop().unwrap();
    let sms = bad.modules.get_mut("sms").unwrap();
    let mut state: serde_json::Value = sms.parse().unwrap();
    state["fsms"][0]["name"] = "nobody".into();
    *sms = lida_runtime::checkpoint::ModuleState::of(&state).unwrap();
    let (agent, world) = configs();
    let error = run_in_process_controlled(
        &agent,
        &world,
        &protocol(),
        &mut Rewards::default(),
        RunControl {
            resume: Some(bad),
            checkpoints: None,
        },
    )
    .unwrap_err()
    .to_string();
    assert!(error.contains("sms") && error.contains("nobody"), "{error}");
}
