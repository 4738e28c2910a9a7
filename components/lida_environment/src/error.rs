//! The environment's error type and the checks that turn an impossible world config into one.
//!
//! The config reaching [`crate::World::new`] has normally been validated by `lida_config`;
//! these checks only guard what the simulation itself cannot do (a zero-length step, a
//! negative mass, more sensors than a frame holds, ...), so that a bad config is an error and
//! never a panic deep inside the physics engine.

use lida_core::bits::MAX_SENSORS;
use lida_core::config::WorldConfig;

/// What can go wrong building or driving a [`crate::World`].
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum WorldError {
    /// More distance sensors than the 64-bit sensor frame can hold.
    #[error("{count} distance sensors configured, at most {max} fit in a sensor frame")]
    TooManySensors {
        /// Sensors in the config.
        count: usize,
        /// [`MAX_SENSORS`].
        max: usize,
    },
    /// A config value the simulation cannot run with.
    #[error("invalid world config: `{field}` {reason}")]
    InvalidConfig {
        /// Dotted path of the offending field, e.g. `time.substeps` or `box[2].mass`.
        field: String,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// An `[[event]]` or `[[regime]]` that cannot be applied (an unknown path, a value of the
    /// wrong type or out of range, a bad regime).
    #[error("invalid world change: {0}")]
    Change(#[from] lida_core::InvalidConfig),
    /// [`crate::World::apply`] got a command index the robot does not have.
    #[error("command index {index} out of range: the robot has {count} commands")]
    CommandOutOfRange {
        /// The index asked for.
        index: usize,
        /// Number of configured commands.
        count: usize,
    },
}

fn invalid(field: impl Into<String>, reason: &'static str) -> WorldError {
    WorldError::InvalidConfig {
        field: field.into(),
        reason,
    }
}

fn finite(field: impl Into<String>, value: f64) -> Result<(), WorldError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(invalid(field, "must be a finite number"))
    }
}

fn positive(field: impl Into<String>, value: f64) -> Result<(), WorldError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(invalid(field, "must be a finite number greater than zero"))
    }
}

fn non_negative(field: impl Into<String>, value: f64) -> Result<(), WorldError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(invalid(field, "must be a finite number, zero or more"))
    }
}

/// Checks everything the simulation needs; the first problem found is returned.
pub(crate) fn validate(config: &WorldConfig) -> Result<(), WorldError> {
    positive("time.step_s", config.time.step_s)?;
    if config.time.substeps == 0 {
        return Err(invalid("time.substeps", "must be at least 1"));
    }
    let arena = &config.arena;
    positive("arena.width", arena.width)?;
    positive("arena.height", arena.height)?;
    positive("arena.wall_thickness", arena.wall_thickness)?;
    non_negative("arena.wall_friction", arena.wall_friction)?;
    for (i, wall) in config.walls.iter().enumerate() {
        finite(format!("wall[{i}].x"), wall.x)?;
        finite(format!("wall[{i}].y"), wall.y)?;
        positive(format!("wall[{i}].width"), wall.width)?;
        positive(format!("wall[{i}].height"), wall.height)?;
        finite(format!("wall[{i}].rotation_deg"), wall.rotation_deg)?;
    }
    for (i, b) in config.boxes.iter().enumerate() {
        positive(format!("box[{i}].width"), b.width)?;
        positive(format!("box[{i}].height"), b.height)?;
        positive(format!("box[{i}].mass"), b.mass)?;
        non_negative(format!("box[{i}].friction"), b.friction)?;
        non_negative(format!("box[{i}].linear_damping"), b.linear_damping)?;
        non_negative(format!("box[{i}].angular_damping"), b.angular_damping)?;
        non_negative(format!("box[{i}].ground_friction"), b.ground_friction)?;
        finite(format!("box[{i}].pose.x"), b.pose.x)?;
        finite(format!("box[{i}].pose.y"), b.pose.y)?;
        finite(format!("box[{i}].pose.heading_deg"), b.pose.heading_deg)?;
    }
    validate_robot(config)
}

/// The robot's part of [`validate`]: body, commands, sensors, bump and stuck.
fn validate_robot(config: &WorldConfig) -> Result<(), WorldError> {
    let robot = &config.robot;
    positive("robot.radius", robot.radius)?;
    positive("robot.mass", robot.mass)?;
    non_negative("robot.friction", robot.friction)?;
    finite("robot.pose.x", robot.pose.x)?;
    finite("robot.pose.y", robot.pose.y)?;
    finite("robot.pose.heading_deg", robot.pose.heading_deg)?;
    finite("robot.forward_speed", robot.forward_speed)?;
    finite("robot.turn_gain", robot.turn_gain)?;
    for (i, c) in robot.commands.iter().enumerate() {
        finite(format!("robot.command[{i}].turn_deg"), c.turn_deg)?;
    }
    if robot.sensors.len() > MAX_SENSORS {
        return Err(WorldError::TooManySensors {
            count: robot.sensors.len(),
            max: MAX_SENSORS,
        });
    }
    for (i, s) in robot.sensors.iter().enumerate() {
        finite(format!("robot.sensor[{i}].mount_deg"), s.mount_deg)?;
        finite(format!("robot.sensor[{i}].facing_deg"), s.facing_deg)?;
        if let Some(range) = s.range_m {
            positive(format!("robot.sensor[{i}].range_m"), range)?;
        }
    }
    let sensing = &robot.sensing;
    non_negative("robot.sensing.fov_deg", sensing.fov_deg)?;
    positive("robot.sensing.range_m", sensing.range_m)?;
    non_negative("robot.sensing.near_m", sensing.near_m)?;
    non_negative("robot.sensing.far_m", sensing.far_m)?;
    if !(0.0..=1.0).contains(&sensing.flip_probability) {
        return Err(invalid(
            "robot.sensing.flip_probability",
            "must lie in [0, 1]",
        ));
    }
    if sensing.rays_per_sensor == 0 {
        return Err(invalid(
            "robot.sensing.rays_per_sensor",
            "must be at least 1",
        ));
    }
    non_negative("robot.bump.half_arc_deg", robot.bump.half_arc_deg)?;
    non_negative(
        "robot.bump.contact_distance_m",
        robot.bump.contact_distance_m,
    )?;
    non_negative(
        "robot.stuck.position_tolerance_m",
        robot.stuck.position_tolerance_m,
    )?;
    non_negative(
        "robot.stuck.heading_tolerance_deg",
        robot.stuck.heading_tolerance_deg,
    )?;
    if robot.stuck.cycles == 0 {
        return Err(invalid("robot.stuck.cycles", "must be at least 1"));
    }
    Ok(())
}
