//! Trial metrics, determinism, reset, box counts and error handling.

mod common;

use common::*;
use lida_core::{Pose2, SensorFrame};
use lida_environment::{TrialMetrics, World, WorldError};

const RADIUS: f64 = 0.045;
const HALF_BOX: f64 = 0.05;

fn pose_bits(p: &Pose2) -> [u64; 3] {
    [p.x.to_bits(), p.y.to_bits(), p.heading.to_bits()]
}

#[test]
fn box_distance_is_the_pushed_path_and_displacement_the_straight_move() {
    let gap = 0.01;
    let start_x = CENTRE.0 + RADIUS + gap + HALF_BOX;
    let mut world = World::new(&config_with(vec![paper_box("b", start_x, CENTRE.1)])).unwrap();
    let forward = command_index(&world, "forward");
    let start = world.box_poses()[0];
    let mut path = 0.0;
    let mut previous = start;
    for _ in 0..60 {
        world.apply(forward).unwrap();
        let now = world.box_poses()[0];
        path += (now.x - previous.x).hypot(now.y - previous.y);
        previous = now;
    }
    let m = world.metrics();
    assert_eq!(m.steps, 60);
    assert!((m.box_distance_m - path).abs() < 1e-12, "{m:?} vs {path}");
    assert_eq!(m.per_box_distance_m.len(), 1);
    assert!((m.per_box_distance_m[0] - m.box_distance_m).abs() < 1e-15);
    let straight = (previous.x - start.x).hypot(previous.y - start.y);
    assert!((m.box_displacement_m - straight).abs() < 1e-12);
    // The robot drove 0.3 m; the box was pushed all but the initial gap, in a straight line.
    assert!((m.box_distance_m - (0.3 - gap)).abs() < 0.01, "{m:?}");
    assert!(m.box_distance_m - m.box_displacement_m < 1e-3, "{m:?}");
    assert!((previous.y - CENTRE.1).abs() < 1e-3, "{previous:?}");
}

#[test]
fn metrics_and_poses_reset() {
    let config = config_with(vec![paper_box("b", CENTRE.0 + 0.11, CENTRE.1)]);
    let mut world = World::new(&config).unwrap();
    let initial_robot = world.robot_pose();
    let initial_boxes = world.box_poses();
    for _ in 0..20 {
        world.apply(command_index(&world, "forward")).unwrap();
    }
    assert!(world.metrics().box_distance_m > 0.0);
    world.reset();
    assert_eq!(
        world.metrics(),
        TrialMetrics {
            box_distance_m: 0.0,
            box_displacement_m: 0.0,
            per_box_distance_m: vec![0.0],
            box_distance_by_name_m: [("b".to_owned(), 0.0)].into(),
            steps: 0,
            regimes: Vec::new(),
            events: Vec::new(),
        }
    );
    assert_eq!(pose_bits(&world.robot_pose()), pose_bits(&initial_robot));
    assert_eq!(
        pose_bits(&world.box_poses()[0]),
        pose_bits(&initial_boxes[0])
    );
}

#[test]
fn turning_next_to_nothing_moves_no_box() {
    let mut world = World::new(&config_with(vec![paper_box("b", 0.3, 0.3)])).unwrap();
    for _ in 0..10 {
        world.apply(command_index(&world, "left_22")).unwrap();
    }
    let m = world.metrics();
    assert_eq!(m.steps, 10);
    assert_eq!(m.box_distance_m, 0.0);
    assert_eq!(m.box_displacement_m, 0.0);
}

/// A cluttered scene: boxes ahead and beside the robot, close to a wall.
fn cluttered() -> lida_core::config::WorldConfig {
    let mut config = config_with(vec![
        paper_box("a", CENTRE.0 + 0.12, CENTRE.1),
        paper_box("b", CENTRE.0 + 0.25, CENTRE.1 + 0.08),
        paper_box("c", CENTRE.0 + 0.2, CENTRE.1 - 0.13),
    ]);
    config.arena.width = 1.9;
    config
}

/// A fixed, forward-heavy command sequence that pushes boxes into each other and the wall.
fn commands(n: usize) -> Vec<usize> {
    (0..n)
        .map(|i| match (i * 7 + i / 5) % 11 {
            0 => 1,
            3 => 4,
            6 => 2,
            9 => 3,
            _ => 0,
        })
        .collect()
}

fn run(world: &mut World, commands: &[usize]) -> (Vec<[u64; 3]>, Vec<SensorFrame>, TrialMetrics) {
    let mut trace = Vec::new();
    let mut frames = Vec::new();
    for &c in commands {
        frames.push(sense(world));
        world.apply(c).unwrap();
        trace.push(pose_bits(&world.robot_pose()));
        trace.extend(world.box_poses().iter().map(pose_bits));
    }
    (trace, frames, world.metrics())
}

#[test]
fn same_config_and_commands_give_bit_identical_trials() {
    let commands = commands(400);
    let mut a = World::new(&cluttered()).unwrap();
    let mut b = World::new(&cluttered()).unwrap();
    let (trace_a, frames_a, metrics_a) = run(&mut a, &commands);
    let (trace_b, frames_b, metrics_b) = run(&mut b, &commands);
    assert!(
        metrics_a.box_distance_m > 0.1,
        "the boxes must move: {metrics_a:?}"
    );
    assert!(
        frames_a.iter().any(|f| f.bits.get(a.layout().bump())),
        "the robot must touch something"
    );
    assert_eq!(trace_a, trace_b);
    assert_eq!(frames_a, frames_b);
    assert_eq!(metrics_a, metrics_b);
    assert_eq!(
        metrics_a.box_distance_m.to_bits(),
        metrics_b.box_distance_m.to_bits()
    );

    a.reset();
    let (trace_r, frames_r, metrics_r) = run(&mut a, &commands);
    assert_eq!(trace_a, trace_r);
    assert_eq!(frames_a, frames_r);
    assert_eq!(metrics_a, metrics_r);
}

#[test]
fn worlds_without_boxes_work() {
    let mut world = World::new(&config()).unwrap();
    assert!(world.box_poses().is_empty());
    for i in 0..20 {
        sense(&mut world);
        world.apply(i % 5).unwrap();
    }
    let m = world.metrics();
    assert_eq!(m.steps, 20);
    assert!(m.per_box_distance_m.is_empty());
    assert_eq!(m.box_distance_m, 0.0);
    assert_eq!(m.box_displacement_m, 0.0);
}

#[test]
fn worlds_with_five_boxes_work() {
    let boxes = (0..5)
        .map(|i| paper_box(&format!("b{i}"), 0.3 + 0.3 * i as f64, 2.5))
        .collect();
    let mut config = config_with(boxes);
    config.boxes[2].pose = lida_core::config::PoseConfig {
        x: CENTRE.0 + RADIUS + HALF_BOX + 0.01,
        y: CENTRE.1,
        heading_deg: 0.0,
    };
    let mut world = World::new(&config).unwrap();
    assert_eq!(world.box_poses().len(), 5);
    assert_eq!(world.box_names(), ["b0", "b1", "b2", "b3", "b4"]);
    for _ in 0..30 {
        world.apply(0).unwrap();
    }
    let m = world.metrics();
    assert_eq!(m.per_box_distance_m.len(), 5);
    for (i, d) in m.per_box_distance_m.iter().enumerate() {
        if i == 2 {
            assert!(*d > 0.1, "{m:?}");
        } else {
            assert_eq!(*d, 0.0, "{m:?}");
        }
    }
}

#[test]
fn out_of_range_commands_are_errors_and_change_nothing() {
    let mut world = World::new(&config()).unwrap();
    let before = world.robot_pose();
    assert_eq!(
        world.apply(5),
        Err(WorldError::CommandOutOfRange { index: 5, count: 5 })
    );
    assert!(world.apply(usize::MAX).is_err());
    assert_eq!(world.robot_pose(), before);
    assert_eq!(world.metrics().steps, 0);
}

#[test]
fn impossible_configs_are_errors_not_panics() {
    let mut c = config();
    c.time.substeps = 0;
    assert!(matches!(
        World::new(&c),
        Err(WorldError::Invalid(ref e)) if e.path == "time.substeps"
    ));

    let mut c = config();
    let sensor = c.robot.sensors[0].clone();
    c.robot.sensors = (0..32)
        .map(|i| lida_core::config::SensorConfig {
            name: format!("s{i}"),
            ..sensor.clone()
        })
        .collect();
    assert!(matches!(
        World::new(&c),
        Err(WorldError::Invalid(ref e)) if e.path == "robot.sensor" && e.message.contains("at most 31")
    ));
    c.robot.sensors.truncate(31);
    let world = World::new(&c).expect("31 sensors fit");
    assert_eq!(world.layout().len(), 64);

    let mut c = config_with(vec![paper_box("b", 1.0, 1.0)]);
    c.boxes[0].mass = -1.0;
    assert!(World::new(&c).is_err());
    let mut c = config();
    c.time.step_s = f64::NAN;
    assert!(World::new(&c).is_err());
    let mut c = config();
    c.robot.sensing.rays_per_sensor = 0;
    assert!(World::new(&c).is_err());
    let mut c = config();
    c.robot.stuck.cycles = 0;
    assert!(World::new(&c).is_err());
    let mut c = config();
    c.robot.radius = 0.0;
    assert!(World::new(&c).is_err());
}

#[test]
fn names_and_step_duration() {
    let world = World::new(&config()).unwrap();
    assert_eq!(
        world.command_names(),
        ["forward", "left_13", "left_22", "right_13", "right_22"]
    );
    assert_eq!(world.layout().len(), 18);
    assert_eq!(world.layout().names()[0], "front_r2.near");
    assert_eq!(world.layout().names()[17], "stuck");
    assert_eq!(world.step_duration_ns(), 50_000_000);
}

#[test]
fn one_ray_sensors_look_along_their_centre() {
    let mut c = config_with(vec![paper_box(
        "b",
        CENTRE.0 + RADIUS + 0.1 + HALF_BOX,
        CENTRE.1 + 0.08,
    )]);
    // The box covers y in [1.53, 1.63]: only the centre ray of front_l2 (rim y = 1.5225)
    // would miss it; with fov 15 the edge ray at +7.5 degrees hits.
    c.robot.sensing.rays_per_sensor = 1;
    let mut world = World::new(&c).unwrap();
    let frame = sense(&mut world);
    assert_eq!(frame.ranges[3], None, "{:?}", frame.ranges);
    c.robot.sensing.rays_per_sensor = 3;
    let mut world = World::new(&c).unwrap();
    let frame = sense(&mut world);
    assert!(frame.ranges[3].is_some(), "{:?}", frame.ranges);
}
