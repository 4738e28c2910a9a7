//! Motor commands in free space and the stuck sensor.

mod common;

use common::*;
use lida_environment::World;

#[test]
fn each_turn_command_turns_by_its_angle_within_one_step() {
    for (name, turn) in [
        ("left_13", 13.0),
        ("left_22", 22.0),
        ("right_13", -13.0),
        ("right_22", -22.0),
    ] {
        for start in [0.0, 170.0, -175.0, 93.0] {
            let mut world = World::new(&config()).unwrap();
            world.set_robot_pose(pose(CENTRE.0, CENTRE.1, start));
            let before = world.robot_pose();
            world.apply(command_index(&world, name)).unwrap();
            let after = world.robot_pose();
            let turned = angle_diff_deg(after.heading, before.heading);
            assert!(
                (turned - turn).abs() < 0.1,
                "{name} from {start}: turned {turned}"
            );
            let moved = (after.x - before.x).hypot(after.y - before.y);
            assert!(moved < 1e-6, "{name} moved {moved}");
        }
    }
}

#[test]
fn turns_accumulate_over_steps() {
    let mut world = World::new(&config()).unwrap();
    let left = command_index(&world, "left_22");
    let start = world.robot_pose().heading;
    for _ in 0..10 {
        world.apply(left).unwrap();
    }
    let turned = angle_diff_deg(world.robot_pose().heading, start);
    assert!((turned - 220.0 + 360.0).abs() < 0.5, "{turned}");
}

#[test]
fn forward_moves_forward_speed_times_step_along_the_heading() {
    for heading in [0.0, 37.0, 90.0, -120.0] {
        let mut world = World::new(&config()).unwrap();
        world.set_robot_pose(pose(CENTRE.0, CENTRE.1, heading));
        let forward = command_index(&world, "forward");
        let before = world.robot_pose();
        world.apply(forward).unwrap();
        let after = world.robot_pose();
        let h = heading.to_radians();
        let (dx, dy) = (after.x - before.x, after.y - before.y);
        let along = dx * h.cos() + dy * h.sin();
        let across = -dx * h.sin() + dy * h.cos();
        assert!((along - 0.1 * 0.05).abs() < 2e-6, "{heading}: {along}");
        assert!(across.abs() < 2e-6, "{heading}: {across}");
        assert!(angle_diff_deg(after.heading, before.heading).abs() < 1e-4);
        for _ in 0..19 {
            world.apply(forward).unwrap();
        }
        let end = world.robot_pose();
        let travelled = (end.x - before.x).hypot(end.y - before.y);
        assert!((travelled - 0.1).abs() < 1e-5, "{heading}: {travelled}");
    }
}

#[test]
fn forward_and_turn_together_drive_an_arc() {
    let mut config = config();
    config.robot.commands[0].turn_deg = 10.0;
    let mut world = World::new(&config).unwrap();
    let before = world.robot_pose();
    world.apply(0).unwrap();
    let after = world.robot_pose();
    assert!((angle_diff_deg(after.heading, before.heading) - 10.0).abs() < 0.1);
    // The chord of the arc points half-way through the turn, to the left of the start.
    assert!(after.y > before.y);
    let chord = (after.x - before.x).hypot(after.y - before.y);
    assert!((chord - 0.005).abs() < 1e-4, "{chord}");
}

#[test]
fn not_stuck_on_the_first_cycle_after_new_or_reset() {
    let mut world = World::new(&config()).unwrap();
    let stuck = world.layout().stuck();
    assert!(!sense(&mut world).bits.get(stuck));
    // Standing still for two cycles is stuck (the paper's definition).
    assert!(sense(&mut world).bits.get(stuck));
    world.reset();
    assert!(!sense(&mut world).bits.get(stuck));
}

#[test]
fn driving_into_a_wall_gets_stuck_once_it_stops_moving() {
    let mut world = World::new(&config()).unwrap();
    // 5.5 cm of free space between the rim and the bottom wall: 11 forward steps.
    world.set_robot_pose(pose(1.5, 0.1, -90.0));
    let forward = command_index(&world, "forward");
    let stuck = world.layout().stuck();
    let mut stuck_bits = Vec::new();
    for _ in 0..30 {
        stuck_bits.push(sense(&mut world).bits.get(stuck));
        world.apply(forward).unwrap();
    }
    stuck_bits.push(sense(&mut world).bits.get(stuck));
    assert!(stuck_bits[..10].iter().all(|s| !s), "{stuck_bits:?}");
    assert!(stuck_bits[15..].iter().all(|s| *s), "{stuck_bits:?}");
    let end = world.robot_pose();
    assert!((end.y - 0.045).abs() < 0.002, "{end:?}");
    assert!((end.x - 1.5).abs() < 1e-4, "{end:?}");
    // Turning away frees it.
    world.apply(command_index(&world, "left_22")).unwrap();
    assert!(!sense(&mut world).bits.get(stuck));
}

#[test]
fn turning_in_place_is_never_stuck() {
    let mut world = World::new(&config()).unwrap();
    let stuck = world.layout().stuck();
    for name in ["left_13", "right_22", "left_22", "right_13"] {
        let command = command_index(&world, name);
        for _ in 0..5 {
            world.apply(command).unwrap();
            assert!(!sense(&mut world).bits.get(stuck), "{name}");
        }
    }
}

#[test]
fn stuck_needs_all_of_more_cycles() {
    let mut config = config();
    config.robot.stuck.cycles = 3;
    let mut world = World::new(&config).unwrap();
    let stuck = world.layout().stuck();
    let forward = command_index(&world, "forward");
    assert!(!sense(&mut world).bits.get(stuck));
    assert!(!sense(&mut world).bits.get(stuck));
    assert!(sense(&mut world).bits.get(stuck));
    world.apply(forward).unwrap();
    assert!(!sense(&mut world).bits.get(stuck));
    assert!(!sense(&mut world).bits.get(stuck));
    assert!(sense(&mut world).bits.get(stuck));
}

#[test]
fn pushing_a_box_into_a_wall_stops_the_robot_without_crushing_the_box() {
    // Top wall at y = 3: the box (half side 0.05) can go no further than y = 2.95.
    let mut world = World::new(&config_with(vec![paper_box("b", 1.5, 2.8)])).unwrap();
    world.set_robot_pose(pose(1.5, 2.8 - 0.05 - 0.045 - 0.005, 90.0));
    let forward = command_index(&world, "forward");
    let (bump, stuck) = (world.layout().bump(), world.layout().stuck());
    let mut last = sense(&mut world);
    for _ in 0..80 {
        world.apply(forward).unwrap();
        last = sense(&mut world);
    }
    let robot = world.robot_pose();
    let b = world.box_poses()[0];
    assert!(b.y <= 2.95 + 0.001, "box pushed into the wall: {b:?}");
    assert!(b.y > 2.94, "box not pushed to the wall: {b:?}");
    let overlap = (robot.y + 0.045) - (b.y - 0.05);
    assert!(overlap < 0.002, "robot drove into the box: {overlap}");
    assert!(
        last.bits.get(bump) && last.bits.get(stuck),
        "{:?}",
        world.layout().describe(last.bits)
    );
}
