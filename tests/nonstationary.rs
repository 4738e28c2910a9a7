//! Non-stationary worlds end to end, with the shipped example worlds: the boxes of
//! `heavy_boxes_at_4.toml` all but stop moving from the fourth trial on, and a run of a world
//! with every kind of change (events, regimes, bit flips, reward noise) is as deterministic
//! as any: the same seed gives the same report and rewards, another seed another run.

mod common;

use common::{condition, root};
use lida_core::config::WorldConfig;
use lida_core::{RewardEvent, Stamp};
use lida_runtime::{Observer, Protocol, RunReport, run_in_process};

fn shipped_world(name: &str) -> WorldConfig {
    let world = lida_config::load_world(root().join(format!("world_configs/{name}.toml"))).unwrap();
    lida_config::validate_world(&world).unwrap();
    world.config
}

fn run(agent: &str, world: &WorldConfig, seed: u64, trials: u32) -> (RunReport, Vec<f64>) {
    #[derive(Default)]
    struct Rewards(Vec<f64>);
    impl Observer for Rewards {
        fn on_reward(&mut self, _: &Stamp, event: &RewardEvent) {
            self.0.push(event.reward);
        }
    }
    let protocol = Protocol {
        seed,
        trials,
        steps: 500,
        ..Protocol::default()
    };
    let mut rewards = Rewards::default();
    let report = run_in_process(&condition(agent), world, &protocol, &mut rewards).unwrap();
    (report, rewards.0)
}

/// The box distance of each of 10 trials of the handcoded agent in `world` (printed, for the
/// numbers of docs/findings.md).
fn handcoded_distances(world: &WorldConfig, seed: u64) -> Vec<f64> {
    let (report, _) = run("handcoded", world, seed, 10);
    let distance: Vec<f64> = report
        .trials
        .iter()
        .map(|t| t.metrics.box_distance_m)
        .collect();
    eprintln!("seed {seed}: box distance per trial (m): {distance:.5?}");
    distance
}

/// The handcoded agent, because it pushes in every trial (a learner may not: the dynamic
/// condition of seed 4 moves no box in its second trial). Measured, seeds 0-4: 0.45-1.0 m
/// per light trial, 5.9-8.9 mm per heavy one. Not the < 1 mm one might expect of 1000 kg:
/// the robot's drive re-imposes its speed at every substep, so each substep's contact passes
/// the box ~m_robot·v/m_box of velocity, ~0.4 mm/s against its damping while pushed.
#[test]
fn boxes_of_1000_kg_from_the_fourth_trial_on_all_but_stop_moving() {
    let world = shipped_world("heavy_boxes_at_4");
    for seed in 0..5 {
        // The numbers of docs/findings.md ("A 1000 kg box still moves").
        let distance = handcoded_distances(&world, seed);
        let (light, heavy) = distance.split_at(3);
        assert!(light.iter().all(|d| *d > 0.3), "seed {seed}: {distance:?}");
        assert!(heavy.iter().all(|d| *d < 0.01), "seed {seed}: {distance:?}");
        let mean = |d: &[f64]| d.iter().sum::<f64>() / d.len() as f64;
        assert!(
            mean(heavy) < mean(light) / 50.0,
            "seed {seed}: {distance:?}"
        );
    }
}

/// The done-when of the issue: with Coulomb friction between boxes and ground
/// (`heavy_boxes_on_rough_ground.toml`, μ = 0.3), an event that makes every box 1000 kg at
/// trial index 3 stops them: under 1 mm a trial from then on, while they moved before.
#[test]
fn boxes_of_1000_kg_on_rough_ground_do_not_move() {
    let world = shipped_world("heavy_boxes_on_rough_ground");
    for seed in 0..5 {
        // The numbers of docs/findings.md ("A 1000 kg box on rough ground").
        let distance = handcoded_distances(&world, seed);
        let (light, heavy) = distance.split_at(3);
        assert!(light.iter().all(|d| *d > 0.0), "seed {seed}: {distance:?}");
        assert!(
            heavy.iter().all(|d| *d < 0.001),
            "seed {seed}: {distance:?}"
        );
    }
}

#[test]
fn a_world_with_every_kind_of_change_is_deterministic_by_seed() {
    let mut world = shipped_world("switching_mirror");
    world.robot.sensing.flip_probability = 0.05;
    world.events = shipped_world("heavy_boxes_at_4").events;
    world.events[0].at.trial = 1;
    let mut agent = condition("dynamic");
    agent.sms.fsm.get_mut("pusher").unwrap().rewards.noise_sd = 0.5;
    let run = |seed| {
        let protocol = Protocol {
            seed,
            trials: 3,
            steps: 200,
            ..Protocol::default()
        };
        let report = run_in_process(&agent, &world, &protocol, &mut ()).unwrap();
        serde_json::to_string(&report).unwrap()
    };
    let a = run(8);
    assert_eq!(a, run(8), "same seed, same run");
    assert_ne!(a, run(9), "another seed, another run");
    let report: RunReport = serde_json::from_str(&a).unwrap();
    for trial in &report.trials {
        assert_eq!(trial.metrics.regimes[0].regime, "base");
        let names: Vec<&String> = trial.metrics.box_distance_by_name_m.keys().collect();
        assert_eq!(names, ["box_left", "box_middle", "box_right"]);
    }
}
