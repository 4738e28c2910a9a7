//! Determinism: the same seed gives bit-identical runs (reports and reward traces); another
//! seed gives another run.

mod common;

use lida_core::{RewardEvent, Stamp, Stamped};
use lida_runtime::{Observer, Protocol, RunReport, run_in_process};

#[derive(Default)]
struct Trace(Vec<String>);

impl Observer for Trace {
    fn on_reward(&mut self, stamp: &Stamp, event: &RewardEvent) {
        let stamped = Stamped::new(stamp.clone(), event);
        self.0.push(serde_json::to_string(&stamped).unwrap());
    }
}

fn run(condition: &str, seed: u64) -> (RunReport, Vec<String>) {
    let protocol = Protocol {
        seed,
        trials: 3,
        steps: 200,
        ..Protocol::default()
    };
    let mut trace = Trace::default();
    let report = run_in_process(
        &common::condition(condition),
        &common::paper_world(),
        &protocol,
        &mut trace,
    )
    .unwrap();
    (report, trace.0)
}

#[test]
fn the_same_seed_gives_identical_runs() {
    for condition in ["dynamic", "handcoded"] {
        let (a, trace_a) = run(condition, 5);
        let (b, trace_b) = run(condition, 5);
        assert_eq!(
            serde_json::to_string(&a).unwrap(),
            serde_json::to_string(&b).unwrap(),
            "{condition}"
        );
        assert_eq!(trace_a, trace_b, "{condition}");
        let (c, trace_c) = run(condition, 6);
        assert_ne!(trace_a, trace_c, "{condition}: another seed, another run");
        assert_ne!(a.tracked_reward_curve, c.tracked_reward_curve);
    }
}

#[test]
fn the_protocol_shapes_the_report() {
    let (report, _) = run("dynamic", 0);
    assert_eq!(report.trials.len(), 3);
    assert!(
        report
            .trials
            .iter()
            .all(|t| t.steps == 200 && t.metrics.steps == 200)
    );
    assert_eq!(report.steps_run, 600);
    // 600 steps sampled every 50: 12 points; each is an average of rewards in [-3, 1].
    assert_eq!(report.tracked_reward_curve.len(), 12);
    assert!(
        report
            .tracked_reward_curve
            .iter()
            .all(|r| (-3.0..=1.0).contains(r))
    );
    // Every cycle broadcasts (201 per trial: the closing one too) and every command is rewarded.
    assert_eq!(report.broadcasts, 603);
    assert_eq!(report.reward_updates, 600);
    assert_eq!(report.missed_updates, 0);
}

#[test]
fn without_a_broadcast_a_command_goes_unrewarded() {
    let agent = lida_config::load_agent(
        common::root().join("tests/data/configs/agent-valid-sparse-broadcasts.toml"),
    )
    .unwrap();
    let protocol = Protocol {
        seed: 2,
        trials: 2,
        steps: 90,
        ..Protocol::default()
    };
    let report = run_in_process(&agent.config, &common::paper_world(), &protocol, &mut ()).unwrap();
    // A broadcast every third cycle (refractory period 2): 31 of the 91 cycles of a trial.
    assert_eq!(report.broadcasts, 2 * 31);
    assert_eq!(
        report.reward_updates + report.missed_updates,
        report.steps_run,
        "every command is rewarded or missed"
    );
    assert_eq!(
        report.reward_updates,
        2 * 30,
        "a broadcast rewards the command just before it"
    );
}
