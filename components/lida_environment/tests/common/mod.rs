//! Shared helpers of the integration tests: a paper-like world config built in code (so the
//! tests do not depend on the shipped TOML file), placed in a large empty arena.

#![allow(dead_code)]

use lida_core::config::*;
use lida_core::{BitSet, Pose2, SensorFrame, Stamp};
use lida_environment::World;

/// Centre of the big test arena: far from every wall.
pub const CENTRE: (f64, f64) = (1.5, 1.5);

/// A box config of the paper's size and mass at (x, y).
pub fn paper_box(name: &str, x: f64, y: f64) -> BoxConfig {
    BoxConfig {
        name: name.to_owned(),
        width: 0.1,
        height: 0.1,
        mass: 0.1,
        friction: 0.5,
        linear_damping: 5.0,
        angular_damping: 5.0,
        ground_friction: 0.0,
        pose: PoseConfig {
            x,
            y,
            heading_deg: 0.0,
        },
    }
}

fn command(name: &str, forward: bool, turn_deg: f64) -> CommandConfig {
    CommandConfig {
        name: name.to_owned(),
        forward,
        turn_deg,
    }
}

fn sensor(name: &str, mount_deg: f64, facing_deg: f64) -> SensorConfig {
    SensorConfig {
        name: name.to_owned(),
        mount_deg,
        facing_deg,
        enabled: true,
        range_m: None,
    }
}

/// The paper's robot and sensors in a 3 m x 3 m arena, robot at [`CENTRE`] facing +x, with
/// the given boxes.
pub fn config_with(boxes: Vec<BoxConfig>) -> WorldConfig {
    WorldConfig {
        time: TimeConfig {
            step_s: 0.05,
            substeps: 5,
        },
        arena: ArenaConfig {
            width: 3.0,
            height: 3.0,
            wall_thickness: 0.05,
            wall_friction: 0.5,
        },
        walls: Vec::new(),
        boxes,
        robot: RobotConfig {
            radius: 0.045,
            mass: 0.2,
            friction: 0.2,
            pose: PoseConfig {
                x: CENTRE.0,
                y: CENTRE.1,
                heading_deg: 0.0,
            },
            forward_speed: 0.1,
            turn_gain: 1.0,
            commands: vec![
                command("forward", true, 0.0),
                command("left_13", false, 13.0),
                command("left_22", false, 22.0),
                command("right_13", false, -13.0),
                command("right_22", false, -22.0),
            ],
            sensing: SensingConfig {
                fov_deg: 15.0,
                range_m: 0.3,
                near_m: 0.15,
                far_m: 0.25,
                rays_per_sensor: 3,
                flip_probability: 0.0,
            },
            sensors: vec![
                sensor("front_r2", -30.0, 0.0),
                sensor("front_r1", -10.0, 0.0),
                sensor("front_l1", 10.0, 0.0),
                sensor("front_l2", 30.0, 0.0),
                sensor("left_front", 70.0, 90.0),
                sensor("left_rear", 110.0, 90.0),
                sensor("right_front", -70.0, -90.0),
                sensor("right_rear", -110.0, -90.0),
            ],
            bump: BumpConfig {
                half_arc_deg: 45.0,
                contact_distance_m: 0.002,
            },
            stuck: StuckConfig {
                position_tolerance_m: 0.0005,
                heading_tolerance_deg: 0.5,
                cycles: 2,
            },
        },
        events: Vec::new(),
        regimes: Vec::new(),
    }
}

/// [`config_with`] no boxes.
pub fn config() -> WorldConfig {
    config_with(Vec::new())
}

/// The bits named `names` under `world`'s layout.
pub fn bits(world: &World, names: &[&str]) -> BitSet {
    let mut bits = BitSet::EMPTY;
    for name in names {
        let index = world
            .layout()
            .index_of(name)
            .unwrap_or_else(|| panic!("no bit {name}"));
        bits.set(index, true);
    }
    bits
}

/// Senses with a default stamp.
pub fn sense(world: &mut World) -> SensorFrame {
    world.sense(Stamp::default()).body
}

/// A pose.
pub fn pose(x: f64, y: f64, heading_deg: f64) -> Pose2 {
    Pose2 {
        x,
        y,
        heading: heading_deg.to_radians(),
    }
}

/// Index of the command called `name`.
pub fn command_index(world: &World, name: &str) -> usize {
    world
        .command_names()
        .iter()
        .position(|n| *n == name)
        .unwrap_or_else(|| panic!("no command {name}"))
}

/// `a - b` wrapped into [-180, 180) degrees.
pub fn angle_diff_deg(a: f64, b: f64) -> f64 {
    let d = (a - b).to_degrees().rem_euclid(360.0);
    if d >= 180.0 { d - 360.0 } else { d }
}
