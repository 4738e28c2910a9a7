//! Distance-sensor geometry and the bump sensor, with real rapier ray casts and queries.

mod common;

use common::*;
use lida_core::BitSet;
use lida_environment::World;

const FRONT: [&str; 4] = ["front_r2", "front_r1", "front_l1", "front_l2"];
const RADIUS: f64 = 0.045;
const HALF_BOX: f64 = 0.05;

/// A world with the robot at [`CENTRE`] facing `heading_deg` and one paper box whose centre
/// is `ahead` metres along the heading and `left` metres to its left, turned with the robot
/// (so the box's face toward the robot is square to the line between them).
fn world_with_box(heading_deg: f64, ahead: f64, left: f64) -> World {
    let h = heading_deg.to_radians();
    let (x, y) = (
        CENTRE.0 + ahead * h.cos() - left * h.sin(),
        CENTRE.1 + ahead * h.sin() + left * h.cos(),
    );
    let mut config = config_with(vec![paper_box("b", x, y)]);
    config.robot.pose.heading_deg = heading_deg;
    config.boxes[0].pose.heading_deg = heading_deg;
    World::new(&config).expect("valid config")
}

fn near_bits(world: &World, sensors: &[&str]) -> BitSet {
    let names: Vec<String> = sensors.iter().map(|s| format!("{s}.near")).collect();
    let refs: Vec<&str> = names.iter().map(String::as_str).collect();
    bits(world, &refs)
}

fn far_bits(world: &World, sensors: &[&str]) -> BitSet {
    let names: Vec<String> = sensors.iter().map(|s| format!("{s}.far")).collect();
    let refs: Vec<&str> = names.iter().map(String::as_str).collect();
    bits(world, &refs)
}

fn sensor_index(world: &World, name: &str) -> usize {
    world.layout().index_of(&format!("{name}.near")).unwrap() / 2
}

/// Range a front sensor mounted at `mount_deg` reads to a face `gap` metres ahead of the rim.
fn front_range(mount_deg: f64, gap: f64) -> f64 {
    RADIUS + gap - RADIUS * mount_deg.to_radians().cos()
}

const HEADINGS: [f64; 4] = [0.0, 90.0, 217.0, -33.0];

#[test]
fn box_ahead_at_a_tenth_lights_exactly_the_front_near_bits() {
    for heading in HEADINGS {
        let mut world = world_with_box(heading, RADIUS + 0.1 + HALF_BOX, 0.0);
        let frame = sense(&mut world);
        assert_eq!(
            world.layout().describe(frame.bits),
            world.layout().describe(near_bits(&world, &FRONT)),
            "heading {heading}"
        );
        for (name, mount) in FRONT.iter().zip([-30.0, -10.0, 10.0, 30.0]) {
            let range = frame.ranges[sensor_index(&world, name)].expect("front sensor hits");
            assert!(
                (range - front_range(mount, 0.1)).abs() < 1e-4,
                "{name} at heading {heading}: {range}"
            );
        }
        for side in ["left_front", "left_rear", "right_front", "right_rear"] {
            assert_eq!(frame.ranges[sensor_index(&world, side)], None, "{side}");
        }
    }
}

#[test]
fn box_ahead_at_a_fifth_lights_the_front_far_bits() {
    for heading in HEADINGS {
        let mut world = world_with_box(heading, RADIUS + 0.2 + HALF_BOX, 0.0);
        let frame = sense(&mut world);
        assert_eq!(
            world.layout().describe(frame.bits),
            world.layout().describe(far_bits(&world, &FRONT)),
            "heading {heading}"
        );
    }
}

#[test]
fn box_ahead_beyond_far_but_in_range_gives_ranges_and_no_bits() {
    for heading in HEADINGS {
        let mut world = world_with_box(heading, RADIUS + 0.28 + HALF_BOX, 0.0);
        let frame = sense(&mut world);
        assert_eq!(frame.bits, BitSet::EMPTY, "heading {heading}");
        for (name, mount) in FRONT.iter().zip([-30.0, -10.0, 10.0, 30.0]) {
            let range = frame.ranges[sensor_index(&world, name)].expect("within range_m");
            assert!(
                (range - front_range(mount, 0.28)).abs() < 1e-4,
                "{name}: {range}"
            );
            assert!((0.25..0.3).contains(&range), "{name}: {range}");
        }
    }
}

#[test]
fn box_beyond_range_is_not_seen() {
    let mut world = world_with_box(0.0, RADIUS + 0.32 + HALF_BOX, 0.0);
    let frame = sense(&mut world);
    assert_eq!(frame.bits, BitSet::EMPTY);
    assert!(
        frame.ranges.iter().all(Option::is_none),
        "{:?}",
        frame.ranges
    );
}

#[test]
fn box_on_the_left_lights_only_the_left_sensors() {
    for heading in HEADINGS {
        let mut world = world_with_box(heading, 0.0, RADIUS + 0.1 + HALF_BOX);
        let frame = sense(&mut world);
        assert_eq!(
            world.layout().describe(frame.bits),
            world
                .layout()
                .describe(near_bits(&world, &["left_front", "left_rear"])),
            "heading {heading}"
        );
    }
}

#[test]
fn box_on_the_right_at_a_fifth_lights_only_the_right_far_bits() {
    for heading in HEADINGS {
        let mut world = world_with_box(heading, 0.0, -(RADIUS + 0.2 + HALF_BOX));
        let frame = sense(&mut world);
        assert_eq!(
            world.layout().describe(frame.bits),
            world
                .layout()
                .describe(far_bits(&world, &["right_front", "right_rear"])),
            "heading {heading}"
        );
    }
}

#[test]
fn nothing_in_range_gives_no_bits_and_no_ranges() {
    let mut world = World::new(&config()).unwrap();
    let frame = sense(&mut world);
    assert_eq!(frame.bits, BitSet::EMPTY);
    assert_eq!(frame.ranges, vec![None; 8]);
    assert_eq!(frame.robot, world.robot_pose());
}

#[test]
fn walls_are_seen_too() {
    // Facing the right wall (x = 3) from 0.1 m away.
    let mut world = World::new(&config()).unwrap();
    world.set_robot_pose(pose(3.0 - RADIUS - 0.1, 1.5, 0.0));
    let frame = sense(&mut world);
    assert_eq!(frame.bits, near_bits(&world, &FRONT));
}

#[test]
fn teleported_box_is_seen_at_its_new_place() {
    let mut world = World::new(&config_with(vec![paper_box("b", 0.3, 0.3)])).unwrap();
    assert_eq!(sense(&mut world).bits, BitSet::EMPTY);
    world.set_box_pose(0, pose(CENTRE.0 + RADIUS + 0.1 + HALF_BOX, CENTRE.1, 0.0));
    world.reset();
    // Reset puts it back far away.
    assert_eq!(sense(&mut world).bits, BitSet::EMPTY);
    for gap in [0.1, 0.2, 0.1, 0.28, 0.1] {
        world.set_box_pose(0, pose(CENTRE.0 + RADIUS + gap + HALF_BOX, CENTRE.1, 0.0));
        let mut bits = sense(&mut world).bits;
        bits.set(world.layout().stuck(), false);
        let expected = match gap {
            0.1 => near_bits(&world, &FRONT),
            0.2 => far_bits(&world, &FRONT),
            _ => BitSet::EMPTY,
        };
        assert_eq!(bits, expected, "gap {gap}");
    }
}

fn bump_bit(world: &World) -> usize {
    world.layout().bump()
}

/// Box square to the robot at `bearing_deg` with a 1 mm gap.
fn touching_box_at(bearing_deg: f64) -> World {
    let b = bearing_deg.to_radians();
    let d = RADIUS + HALF_BOX + 0.001;
    let mut config = config_with(vec![paper_box(
        "b",
        CENTRE.0 + d * b.cos(),
        CENTRE.1 + d * b.sin(),
    )]);
    config.boxes[0].pose.heading_deg = bearing_deg;
    World::new(&config).unwrap()
}

#[test]
fn box_touching_the_front_bumps() {
    for bearing in [0.0, 30.0, -40.0] {
        let mut world = touching_box_at(bearing);
        let frame = sense(&mut world);
        assert!(frame.bits.get(bump_bit(&world)), "bearing {bearing}");
    }
}

#[test]
fn box_touching_the_back_or_sides_does_not_bump() {
    for bearing in [180.0, 90.0, -90.0, 60.0, -135.0] {
        let mut world = touching_box_at(bearing);
        let frame = sense(&mut world);
        assert!(!frame.bits.get(bump_bit(&world)), "bearing {bearing}");
    }
}

#[test]
fn box_a_few_millimetres_ahead_does_not_bump() {
    let mut world = world_with_box(0.0, RADIUS + HALF_BOX + 0.005, 0.0);
    let frame = sense(&mut world);
    assert!(!frame.bits.get(bump_bit(&world)));
    assert!(frame.bits.get(world.layout().near(0)));
}

#[test]
fn pushing_a_box_keeps_the_bump_on() {
    let mut world = world_with_box(0.0, RADIUS + HALF_BOX + 0.01, 0.0);
    let forward = command_index(&world, "forward");
    assert!(!sense(&mut world).bits.get(bump_bit(&world)));
    for step in 0..30 {
        world.apply(forward).unwrap();
        let frame = sense(&mut world);
        if step >= 3 {
            assert!(frame.bits.get(bump_bit(&world)), "step {step}");
            assert!(!frame.bits.get(world.layout().stuck()), "step {step}");
        }
    }
}

#[test]
fn wall_in_front_bumps_and_wall_behind_does_not() {
    let mut world = World::new(&config()).unwrap();
    world.set_robot_pose(pose(3.0 - RADIUS - 0.001, 1.5, 0.0));
    assert!(sense(&mut world).bits.get(bump_bit(&world)));
    world.set_robot_pose(pose(3.0 - RADIUS - 0.001, 1.5, 180.0));
    assert!(!sense(&mut world).bits.get(bump_bit(&world)));
}
