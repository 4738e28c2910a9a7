//! The SMS's learning, end to end: rewards are cued by the conscious broadcast (no broadcast,
//! no update), only the issuing FSM learns, and every update of a real run obeys eq. (1) with
//! the learning rate its policy gives from the error memory before the error.

mod common;

use lida_config::{AgentModules, layout_of};
use lida_core::{
    Behaviour, BitSet, Broadcast, Component, RewardEvent, RewardUpdate, SensoryData, Situation,
    Stamp,
};
use lida_runtime::{Observer, Protocol, run_in_process};
use lida_sms::SmsInput;
use std::collections::HashMap;

fn stamp(step: u32) -> Stamp {
    Stamp {
        step,
        ..Stamp::default()
    }
}

#[test]
fn rewards_follow_broadcasts_and_only_the_issuer_learns() {
    let world = common::paper_world();
    let layout = layout_of(&world);
    let mut m = AgentModules::build(&common::condition("dynamic"), &world, 3).unwrap();
    let mut bits = BitSet::EMPTY;
    bits.set(layout.bump(), true);
    let behaviour = Behaviour {
        name: "push_box".into(),
        activation: 1.0,
    };
    let broadcast = |_step: u32| Broadcast {
        codelet: "c".into(),
        content: Situation {
            nodes: bits,
            structures: BitSet::EMPTY,
        },
        activation: 1.0,
    };
    let pusher = m.sms.fsm_index("pusher").unwrap();
    m.sms.start_trial(0);
    let cycle = |m: &mut AgentModules, step: u32, with_broadcast: bool| {
        let b = broadcast(step);
        let at = stamp(step);
        m.sms
            .process(SmsInput {
                stamp: &at,
                dorsal: &SensoryData { bits },
                broadcast: with_broadcast.then_some(&b),
                broadcast_stamp: &at,
                behaviour: Some(&behaviour),
            })
            .expect("the dynamic policy's β is valid")
    };
    let out0 = cycle(&mut m, 0, true);
    assert!(out0.reward.is_none(), "nothing to reward yet");
    let c0 = out0.command.unwrap();
    assert_eq!(c0.fsm, pusher, "bump gives the pusher control");
    let out1 = cycle(&mut m, 1, true);
    let event = out1
        .reward
        .expect("the broadcast of step 1 rewards the command of step 0");
    let update = event.update.expect("learned mode updates Q");
    assert_eq!((update.fsm.as_str(), update.step), ("pusher", 0));
    let expected_reward = if update.command == "forward" {
        1.0
    } else {
        0.0
    };
    assert_eq!(update.reward, expected_reward);
    // First update: empty memory, β = 0.5, Q = 0 everywhere.
    assert_eq!(
        (
            update.n,
            update.s,
            update.beta,
            update.q_before,
            update.max_next_q
        ),
        (0.0, 0.0, 0.5, 0.0, 0.0)
    );
    assert_eq!(update.q_after, 0.5 * expected_reward);
    let sms = &m.sms;
    for (i, fsm) in sms.fsms().iter().enumerate() {
        let expected_n = u64::from(i == pusher && expected_reward != 0.0);
        assert_eq!(
            fsm.errors.n, expected_n,
            "{}: only the issuing FSM learns",
            fsm.name
        );
    }
    // No broadcast at step 2: the command of step 1 is never rewarded.
    assert!(cycle(&mut m, 2, false).reward.is_none());
    let out3 = cycle(&mut m, 3, true);
    assert_eq!(
        out3.reward.unwrap().update.unwrap().step,
        2,
        "step 1 was skipped, step 2 is rewarded"
    );
    assert_eq!(m.sms.stats().missed, 1);
    assert_eq!(m.sms.stats().updates, 2);
}

#[derive(Default)]
struct Collect(Vec<RewardEvent>);

impl Observer for Collect {
    fn on_reward(&mut self, _: &Stamp, event: &RewardEvent) {
        self.0.push(event.clone());
    }
}

fn run_updates(condition: &str, seed: u64) -> Vec<RewardUpdate> {
    let protocol = Protocol {
        seed,
        trials: 2,
        steps: 300,
        ..Protocol::default()
    };
    let mut collect = Collect::default();
    run_in_process(
        &common::condition(condition),
        &common::paper_world(),
        &protocol,
        &mut collect,
    )
    .unwrap();
    collect.0.into_iter().filter_map(|e| e.update).collect()
}

/// Replays eq. (1)-(3) over a trace, with our own Q table and error memories.
fn check_trace(updates: &[RewardUpdate], beta_of: impl Fn(u64, u64) -> f64) {
    let mut q: HashMap<(String, u64, String), f64> = HashMap::new();
    let mut memory: HashMap<String, (u64, u64, Option<bool>)> = HashMap::new();
    assert!(
        updates.len() > 500,
        "a real run makes many updates ({})",
        updates.len()
    );
    for u in updates {
        let key = (u.fsm.clone(), u.state, u.command.clone());
        assert_eq!(u.q_before, *q.get(&key).unwrap_or(&0.0), "{u:?}");
        let (n, s, last) = memory.entry(u.fsm.clone()).or_default();
        assert_eq!(
            (u.n, u.s),
            (*n as f64, *s as f64),
            "error memory before the error: {u:?}"
        );
        assert_eq!(u.beta, beta_of(*n, *s), "{u:?}");
        assert_eq!(u.delta, u.reward + 0.9 * u.max_next_q - u.q_before, "{u:?}");
        assert_eq!(u.q_after, u.q_before + u.beta * u.delta, "{u:?}");
        if u.delta != 0.0 {
            let positive = u.delta > 0.0;
            if last.is_some_and(|l| l != positive) {
                *s += 1;
            }
            *n += 1;
            *last = Some(positive);
        }
        q.insert(key, u.q_after);
    }
}

#[test]
fn every_update_of_a_dynamic_run_obeys_equations_one_to_three() {
    let updates = run_updates("dynamic", 11);
    check_trace(&updates, |n, s| {
        1.0 / (1.0 + (-(n as f64 - 2.0 * s as f64)).exp())
    });
    assert!(
        updates.iter().any(|u| u.beta != 0.5),
        "β moves with the memory of errors"
    );
    assert!(updates.iter().any(|u| u.fsm == "pusher") && updates.iter().any(|u| u.fsm == "finder"));
}

#[test]
fn every_update_of_a_constant_run_uses_its_beta() {
    check_trace(&run_updates("constant_0.9", 11), |_, _| 0.9);
}

#[test]
fn random_and_handcoded_runs_earn_rewards_but_do_not_learn() {
    for condition in ["random", "handcoded"] {
        let protocol = Protocol {
            seed: 1,
            trials: 1,
            steps: 200,
            ..Protocol::default()
        };
        let mut collect = Collect::default();
        let report = run_in_process(
            &common::condition(condition),
            &common::paper_world(),
            &protocol,
            &mut collect,
        )
        .unwrap();
        assert_eq!(report.reward_updates, 0, "{condition}");
        assert_eq!(collect.0.len(), 200, "{condition}: one reward per command");
        assert!(collect.0.iter().all(|e| e.update.is_none()));
    }
}
