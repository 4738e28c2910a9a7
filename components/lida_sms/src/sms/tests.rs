//! Command choice against the SMS's own stream: with every Q tied, `tie_break = "random"`
//! draws among the tie exactly as the learned mode always did, `"first"` takes the first
//! command and draws nothing (only ε's draw is taken); reward noise changes rewards only.

use super::*;
use lida_core::config::{Condition, HandcodedRule, RewardRule, RewardSchedule};
use std::collections::BTreeMap;

const COMMANDS: [&str; 3] = ["a", "b", "c"];

fn config(tie_break: TieBreak, noise_sd: f64) -> SmsConfig {
    let fsm = FsmConfig {
        trigger: None,
        persistence_steps: 0,
        state_bits: Vec::new(),
        commands: COMMANDS.map(String::from).to_vec(),
        rewards: RewardSchedule {
            default: 0.0,
            noise_sd,
            rules: vec![RewardRule {
                commands: vec!["a".into()],
                when: Condition::default(),
                reward: 1.0,
            }],
        },
        handcoded: Vec::<HandcodedRule>::new(),
    };
    SmsConfig {
        behaviour: "go".into(),
        priority: vec!["only".into()],
        selection: SelectionMode::Learned,
        gamma: 0.9,
        epsilon: 0.5,
        tie_break,
        initial_q: 0.0,
        learning_rate: Some(LearningRateConfig {
            params: BTreeMap::from([("beta".to_owned(), 0.0)]),
            ..LearningRateConfig::named("constant")
        }),
        switch: Vec::new(),
        fsm: BTreeMap::from([("only".to_owned(), fsm)]),
    }
}

fn sms(config: &SmsConfig, seed: u64) -> SensoryMotorSystem {
    let layout = BitLayout::from_sensor_names::<&str>(&[]);
    let registry = PolicyRegistry::default();
    let mut sms = SensoryMotorSystem::new(config, &layout, &[], &COMMANDS, &registry, seed)
        .expect("a valid SMS");
    sms.start_trial(0);
    sms
}

/// The commands chosen in `cycles` cycles, and the rewards earned, with a broadcast every
/// cycle (β = 0 keeps every Q at 0, so every choice is a three-way tie).
fn choices(sms: &mut SensoryMotorSystem, cycles: u32) -> (Vec<usize>, Vec<f64>) {
    let behaviour = Behaviour {
        name: "go".into(),
        activation: 1.0,
    };
    let (mut commands, mut rewards) = (Vec::new(), Vec::new());
    for step in 0..cycles {
        let stamp = Stamp {
            step,
            ..Stamp::default()
        };
        let broadcast = Broadcast {
            codelet: "c".into(),
            content: Default::default(),
            activation: 1.0,
        };
        let out = sms
            .process(SmsInput {
                stamp: &stamp,
                dorsal: &SensoryData {
                    bits: BitSet::EMPTY,
                },
                broadcast: Some(&broadcast),
                broadcast_stamp: &stamp,
                behaviour: Some(&behaviour),
            })
            .expect("β = 0 is valid");
        commands.push(out.command.expect("a command").command);
        rewards.extend(out.reward.map(|r| r.reward));
    }
    (commands, rewards)
}

#[test]
fn random_ties_draw_from_the_stream_as_before_and_first_ties_draw_nothing() {
    let seed = 21;
    for tie_break in [TieBreak::Random, TieBreak::First] {
        let (chosen, _) = choices(&mut sms(&config(tie_break, 0.0), seed), 400);
        let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(seed, NAME, 0));
        let expected: Vec<usize> = (0..400)
            .map(|_| {
                let explore = rng.random::<f64>() < 0.5;
                match (explore, tie_break) {
                    (false, TieBreak::First) => 0,
                    _ => rng.random_range(0..3),
                }
            })
            .collect();
        assert_eq!(chosen, expected, "{tie_break:?}");
        let firsts = chosen.iter().filter(|&&c| c == 0).count();
        match tie_break {
            // Exploit (half the time) always takes `a`; explore takes it a third of the time.
            TieBreak::First => assert!((230..=300).contains(&firsts), "{firsts}"),
            TieBreak::Random => assert!((100..=170).contains(&firsts), "{firsts}"),
        }
    }
}

#[test]
fn reward_noise_moves_rewards_but_not_choices() {
    let seed = 4;
    let (clean_commands, clean) = choices(&mut sms(&config(TieBreak::Random, 0.0), seed), 300);
    let (commands, noisy) = choices(&mut sms(&config(TieBreak::Random, 0.2), seed), 300);
    assert_eq!(
        commands, clean_commands,
        "the noise has a stream of its own"
    );
    assert!(clean.iter().all(|r| *r == 0.0 || *r == 1.0));
    let deviations: Vec<f64> = noisy.iter().zip(&clean).map(|(n, c)| n - c).collect();
    assert!(deviations.iter().all(|d| *d != 0.0 && d.abs() < 1.5));
    let sd = (deviations.iter().map(|d| d * d).sum::<f64>() / deviations.len() as f64).sqrt();
    assert!((sd - 0.2).abs() < 0.03, "{sd}");
    let (_, again) = choices(&mut sms(&config(TieBreak::Random, 0.2), seed), 300);
    assert_eq!(again, noisy, "same seed, same noise");
    let bad = config(TieBreak::Random, -0.1);
    let layout = BitLayout::from_sensor_names::<&str>(&[]);
    let e = SensoryMotorSystem::new(&bad, &layout, &[], &COMMANDS, &PolicyRegistry::default(), 0)
        .unwrap_err();
    assert_eq!(e.path, "sms.fsm.only.rewards.noise_sd");
}

/// Free-running, the SMS's newest broadcast at cycle k is of step k − 1 (the dorsal stream
/// outruns the broadcast's four hops): it rewards the command of step k − 2, whose
/// consequences it shows, and never the one of step k − 1 (sensed before that command moved
/// anything). The closing cycle drops the commands whose broadcasts did not come, and counts them.
#[test]
fn a_lagging_broadcast_rewards_the_command_before_its_own_step() {
    let mut sms = sms(&config(TieBreak::First, 0.0), 3);
    let behaviour = Behaviour {
        name: "go".into(),
        activation: 1.0,
    };
    let broadcast = Broadcast {
        codelet: "c".into(),
        content: Default::default(),
        activation: 1.0,
    };
    let dorsal = SensoryData {
        bits: BitSet::EMPTY,
    };
    let mut rewarded = Vec::new();
    for step in 0..=6 {
        let stamp = Stamp {
            step,
            closing: step == 6,
            ..Stamp::default()
        };
        let older = Stamp {
            step: step.saturating_sub(1),
            ..Stamp::default()
        };
        let out = sms
            .process(SmsInput {
                stamp: &stamp,
                dorsal: &dorsal,
                broadcast: (step > 0).then_some(&broadcast),
                broadcast_stamp: &older,
                behaviour: Some(&behaviour),
            })
            .expect("β = 0 is valid");
        assert_eq!(out.command.is_some(), step < 6, "step {step}");
        rewarded.extend(out.reward.and_then(|r| r.update).map(|u| u.step));
    }
    assert_eq!(
        rewarded,
        [0, 1, 2, 3, 4],
        "broadcast k-1 at cycle k rewards k-2"
    );
    let stats = sms.stats();
    assert_eq!(
        (stats.updates, stats.missed),
        (5, 1),
        "step 5's broadcast never came"
    );
}
