//! A world that changes during a run: events hold from their (trial, step) on, in later trials
//! too; regimes switch only at block ends and say so in the metrics; a mirrored robot turns
//! the other way; disabled and short sensors see less; bit flips come from a seeded stream.

mod common;

use common::*;
use lida_core::config::{EventConfig, EventTime, RegimeConfig, SetTable, SetValue, WorldConfig};
use lida_environment::{RegimeTrace, World};

fn table(entries: &[(&str, SetValue)]) -> SetTable {
    entries
        .iter()
        .map(|(path, value)| (path.to_string(), value.clone()))
        .collect()
}

fn event(trial: u32, step: Option<u32>, entries: &[(&str, SetValue)]) -> EventConfig {
    EventConfig {
        at: EventTime { trial, step },
        set: table(entries),
    }
}

fn regime(name: &str, block_steps: u32, stay: f64, entries: &[(&str, SetValue)]) -> RegimeConfig {
    RegimeConfig {
        name: name.into(),
        block_steps,
        stay_probability: stay,
        set: table(entries),
    }
}

/// A box 0.11 m ahead of the robot, touched after a couple of steps of driving forward.
fn pushing_world() -> WorldConfig {
    config_with(vec![paper_box("b", CENTRE.0 + 0.11, CENTRE.1)])
}

fn push(world: &mut World, steps: u32) -> f64 {
    let forward = command_index(world, "forward");
    for _ in 0..steps {
        world.sense(Default::default());
        world.apply(forward).unwrap();
    }
    world.metrics().box_distance_m
}

#[test]
fn a_trial_event_holds_from_its_trial_on_after_every_reset() {
    let mut config = pushing_world();
    config.events = vec![event(2, None, &[("box.*.mass", SetValue::Number(1000.0))])];
    let mut world = World::new(&config).unwrap();
    let mut moved = Vec::new();
    for trial in 0..4 {
        world.start_trial(trial);
        let mass = world.in_force().boxes[0].mass;
        assert_eq!(mass, if trial >= 2 { 1000.0 } else { 0.1 });
        moved.push(push(&mut world, 60));
    }
    assert!(moved[0] > 0.1 && moved[1] == moved[0], "{moved:?}");
    assert!(
        moved[2] < moved[0] / 10.0 && moved[3] == moved[2],
        "{moved:?}"
    );
    world.start_trial(0);
    assert_eq!(
        world.in_force().boxes[0].mass,
        0.1,
        "trial 0 again: before the event"
    );
    assert_eq!(
        world.config().boxes[0].mass,
        0.1,
        "the file's world is untouched"
    );
}

#[test]
fn a_step_event_applies_before_that_steps_physics() {
    let mut config = config();
    config.events = vec![event(
        0,
        Some(3),
        &[("robot.turn_gain", SetValue::Number(-1.0))],
    )];
    let mut world = World::new(&config).unwrap();
    let left = command_index(&world, "left_13");
    let mut turns = Vec::new();
    for _ in 0..6 {
        let before = world.robot_pose().heading;
        world.apply(left).unwrap();
        turns.push(angle_diff_deg(world.robot_pose().heading, before).round());
    }
    assert_eq!(turns, [13.0, 13.0, 13.0, -13.0, -13.0, -13.0]);
}

#[test]
fn a_turn_gain_of_minus_one_mirrors_left_and_right_exactly() {
    let mut mirrored = config();
    mirrored.robot.turn_gain = -1.0;
    let mut a = World::new(&mirrored).unwrap();
    let mut b = World::new(&config()).unwrap();
    for (left, right) in [
        ("left_13", "right_13"),
        ("right_22", "left_22"),
        ("forward", "forward"),
    ] {
        a.apply(command_index(&a, left)).unwrap();
        b.apply(command_index(&b, right)).unwrap();
        assert_eq!(a.robot_pose(), b.robot_pose(), "{left} mirrored is {right}");
    }
}

#[test]
fn disabled_and_short_sensors_see_less() {
    // A box 0.2 m ahead of the rim: FAR for the front sensors.
    let mut config = config_with(vec![paper_box(
        "b",
        CENTRE.0 + 0.045 + 0.2 + 0.05,
        CENTRE.1,
    )]);
    let seen = sense(&mut World::new(&config).unwrap());
    assert!(seen.ranges[1].is_some(), "{seen:?}");
    assert!(
        seen.bits
            .any_of(bits(&World::new(&config).unwrap(), &["front_r1.far"]))
    );
    config.robot.sensors[1].enabled = false;
    config.robot.sensors[2].range_m = Some(0.1);
    let mut world = World::new(&config).unwrap();
    let frame = sense(&mut world);
    let blind = bits(
        &world,
        &[
            "front_r1.near",
            "front_r1.far",
            "front_l1.near",
            "front_l1.far",
        ],
    );
    assert_eq!((frame.ranges[1], frame.ranges[2]), (None, None));
    assert!(
        !frame.bits.any_of(blind),
        "{:?}",
        world.layout().describe(frame.bits)
    );
    assert!(frame.ranges[0].is_some(), "the other sensors still see it");
}

#[test]
fn bit_flips_come_from_a_seeded_stream_per_trial() {
    let frames = |p: f64, seed: u64, trial: u32| {
        let mut config = config();
        config.robot.sensing.flip_probability = p;
        let mut world = World::seeded(&config, seed).unwrap();
        world.start_trial(trial);
        (0..400)
            .map(|_| sense(&mut world).bits.0)
            .collect::<Vec<u64>>()
    };
    let clean = frames(0.0, 1, 0);
    let all = (1u64 << 18) - 1;
    assert!(
        frames(1.0, 1, 0)
            .iter()
            .zip(&clean)
            .all(|(f, c)| f ^ c == all)
    );
    let noisy = frames(0.25, 1, 0);
    assert_eq!(noisy, frames(0.25, 1, 0), "same seed and trial, same flips");
    assert_ne!(noisy, frames(0.25, 2, 0));
    assert_ne!(noisy, frames(0.25, 1, 1));
    let flipped: u32 = noisy
        .iter()
        .zip(&clean)
        .map(|(f, c)| (f ^ c).count_ones())
        .sum();
    // 400 frames × 18 bits at p = 0.25: mean 1800, sd ≈ 37.
    assert!((1650..=1950).contains(&flipped), "{flipped}");
}

#[test]
fn regimes_switch_at_block_ends_and_the_metrics_say_when() {
    let mut config = config();
    config.regimes = vec![regime(
        "mirror",
        5,
        0.5,
        &[("robot.turn_gain", SetValue::Number(-1.0))],
    )];
    let mut world = World::seeded(&config, 4).unwrap();
    let mut trace = RegimeTrace::new(&config, 4).unwrap().expect("a regime");
    let left = command_index(&world, "left_13");
    for trial in 0..3 {
        world.start_trial(trial);
        let mut labels = Vec::new();
        for step in 0..100 {
            world.sense(Default::default());
            let label = world.regime().unwrap();
            assert_eq!(label, trace.label(trial, step), "trial {trial} step {step}");
            let before = world.robot_pose().heading;
            world.apply(left).unwrap();
            let turned = angle_diff_deg(world.robot_pose().heading, before).round();
            assert_eq!(turned, if label == "mirror" { -13.0 } else { 13.0 });
            labels.push(label);
        }
        assert_eq!(labels[0], "base", "each trial starts in base");
        let spans = world.metrics().regimes;
        assert!(spans.len() > 2, "trial {trial}: {spans:?}");
        for (i, label) in labels.iter().enumerate() {
            let span = spans
                .iter()
                .rev()
                .find(|s| s.from_step as usize <= i)
                .unwrap();
            assert_eq!(&span.regime, label);
            if i % 5 != 0 {
                assert_eq!(label, &labels[i - 1], "no switch inside a block");
            }
        }
    }
}

#[test]
fn an_impossible_change_is_an_error_not_a_panic() {
    let mut config = config();
    config.events = vec![event(0, None, &[("box.*.mas", SetValue::Number(1.0))])];
    let e = World::new(&config).err().expect("unknown path");
    assert!(
        e.to_string().contains("unknown world path `box.*.mas`"),
        "{e}"
    );
    config.events = vec![event(0, None, &[("robot.turn_gain", SetValue::Bool(true))])];
    assert!(World::new(&config).is_err());
}
