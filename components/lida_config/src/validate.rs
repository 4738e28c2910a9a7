//! The validation pass: every value checked once, every cross reference resolved.

use crate::modules::AgentModules;
use crate::{ConfigError, Loaded};
use lida_core::InvalidConfig;
use lida_core::bits::MAX_SENSORS;
use lida_core::config::{AgentConfig, Changes, RobotConfig, WorldConfig};
use std::cmp::Ordering;

/// Validates an agent against the world it will live in, by building its modules.
pub fn validate_agent(agent: &Loaded<AgentConfig>, world: &WorldConfig) -> Result<(), ConfigError> {
    AgentModules::build(&agent.config, world, 0)
        .map(drop)
        .map_err(|e| agent.locate(&e))
}

/// Validates a world's geometry, sensors and commands.
pub fn validate_world(world: &Loaded<WorldConfig>) -> Result<(), ConfigError> {
    check_world(&world.config).map_err(|e| world.locate(&e))
}

fn positive(path: &str, v: f64) -> Result<(), InvalidConfig> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(InvalidConfig::new(
            path,
            format!("must be a finite number > 0, got {v}"),
        ))
    }
}

fn non_negative(path: &str, v: f64) -> Result<(), InvalidConfig> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(InvalidConfig::new(
            path,
            format!("must be a finite number ≥ 0, got {v}"),
        ))
    }
}

fn unique_names<'a>(path: &str, names: impl Iterator<Item = &'a str>) -> Result<(), InvalidConfig> {
    let mut seen = Vec::new();
    for (i, name) in names.enumerate() {
        if name.is_empty() || name.contains(['.', ' ']) {
            return Err(InvalidConfig::new(
                format!("{path}[{i}].name"),
                format!("`{name}`: names are non-empty, without dots or spaces"),
            ));
        }
        if seen.contains(&name) {
            return Err(InvalidConfig::new(
                format!("{path}[{i}].name"),
                format!("`{name}` is used twice"),
            ));
        }
        seen.push(name);
    }
    Ok(())
}

fn inside(path: &str, world: &WorldConfig, x: f64, y: f64) -> Result<(), InvalidConfig> {
    let a = &world.arena;
    if (0.0..=a.width).contains(&x) && (0.0..=a.height).contains(&y) {
        Ok(())
    } else {
        Err(InvalidConfig::new(
            path,
            format!(
                "({x}, {y}) lies outside the arena [0, {}] × [0, {}]",
                a.width, a.height
            ),
        ))
    }
}

/// Every check of a world config, in the order a reader meets the sections: the first
/// failure is the one reported.
pub fn check_world(w: &WorldConfig) -> Result<(), InvalidConfig> {
    positive("time.step_s", w.time.step_s)?;
    if w.time.substeps == 0 {
        return Err(InvalidConfig::new("time.substeps", "must be at least 1"));
    }
    check_arena(w)?;
    check_boxes(w)?;
    check_robot_body(w)?;
    check_commands(&w.robot)?;
    check_sensors(&w.robot)?;
    check_contact(&w.robot)?;
    // Events and regimes last: their paths name the boxes, commands and sensors above.
    Changes::compile(w).map(drop)
}

/// The arena's size and its walls: positive extents, finite positions.
fn check_arena(w: &WorldConfig) -> Result<(), InvalidConfig> {
    positive("arena.width", w.arena.width)?;
    positive("arena.height", w.arena.height)?;
    positive("arena.wall_thickness", w.arena.wall_thickness)?;
    non_negative("arena.wall_friction", w.arena.wall_friction)?;
    for (i, wall) in w.walls.iter().enumerate() {
        positive(&format!("wall[{i}].width"), wall.width)?;
        positive(&format!("wall[{i}].height"), wall.height)?;
        for (f, v) in [
            ("x", wall.x),
            ("y", wall.y),
            ("rotation_deg", wall.rotation_deg),
        ] {
            if !v.is_finite() {
                return Err(InvalidConfig::new(
                    format!("wall[{i}].{f}"),
                    "must be finite",
                ));
            }
        }
    }
    Ok(())
}

/// The boxes: unique names, physical values in range, each placed inside the arena.
fn check_boxes(w: &WorldConfig) -> Result<(), InvalidConfig> {
    unique_names("box", w.boxes.iter().map(|b| b.name.as_str()))?;
    for (i, b) in w.boxes.iter().enumerate() {
        let p = format!("box[{i}]");
        positive(&format!("{p}.width"), b.width)?;
        positive(&format!("{p}.height"), b.height)?;
        positive(&format!("{p}.mass"), b.mass)?;
        non_negative(&format!("{p}.friction"), b.friction)?;
        non_negative(&format!("{p}.linear_damping"), b.linear_damping)?;
        non_negative(&format!("{p}.angular_damping"), b.angular_damping)?;
        non_negative(&format!("{p}.ground_friction"), b.ground_friction)?;
        inside(&format!("{p}.pose"), w, b.pose.x, b.pose.y)?;
    }
    Ok(())
}

/// The robot's body: its physical values and a start pose inside the arena.
fn check_robot_body(w: &WorldConfig) -> Result<(), InvalidConfig> {
    let r = &w.robot;
    positive("robot.radius", r.radius)?;
    positive("robot.mass", r.mass)?;
    non_negative("robot.friction", r.friction)?;
    non_negative("robot.forward_speed", r.forward_speed)?;
    if !r.turn_gain.is_finite() {
        return Err(InvalidConfig::new("robot.turn_gain", "must be finite"));
    }
    inside("robot.pose", w, r.pose.x, r.pose.y)
}

/// The robot's commands: between 1 and 64, uniquely named, each turning at most half a circle.
fn check_commands(r: &RobotConfig) -> Result<(), InvalidConfig> {
    if r.commands.is_empty() {
        return Err(InvalidConfig::new(
            "robot.command",
            "the robot needs at least one command",
        ));
    }
    if r.commands.len() > 64 {
        return Err(InvalidConfig::new("robot.command", "at most 64 commands"));
    }
    unique_names("robot.command", r.commands.iter().map(|c| c.name.as_str()))?;
    for (i, c) in r.commands.iter().enumerate() {
        if !c.turn_deg.is_finite() || c.turn_deg.abs() > 180.0 {
            return Err(InvalidConfig::new(
                format!("robot.command[{i}].turn_deg"),
                "must lie in [-180, 180]",
            ));
        }
    }
    Ok(())
}

/// The distance sensors: the shared sensing ranges (near < far ≤ range), then each sensor.
fn check_sensors(r: &RobotConfig) -> Result<(), InvalidConfig> {
    let s = &r.sensing;
    positive("robot.sensing.fov_deg", s.fov_deg)?;
    positive("robot.sensing.near_m", s.near_m)?;
    if s.far_m.partial_cmp(&s.near_m) != Some(Ordering::Greater) {
        return Err(InvalidConfig::new(
            "robot.sensing.far_m",
            format!("must exceed near_m ({})", s.near_m),
        ));
    }
    if s.range_m.partial_cmp(&s.far_m).is_none_or(Ordering::is_lt) {
        return Err(InvalidConfig::new(
            "robot.sensing.range_m",
            format!("must be at least far_m ({})", s.far_m),
        ));
    }
    if s.rays_per_sensor == 0 {
        return Err(InvalidConfig::new(
            "robot.sensing.rays_per_sensor",
            "must be at least 1",
        ));
    }
    if !(0.0..=1.0).contains(&s.flip_probability) {
        return Err(InvalidConfig::new(
            "robot.sensing.flip_probability",
            format!("must lie in [0, 1], got {}", s.flip_probability),
        ));
    }
    if r.sensors.len() > MAX_SENSORS {
        return Err(InvalidConfig::new(
            "robot.sensor",
            format!("at most {MAX_SENSORS} sensors"),
        ));
    }
    unique_names("robot.sensor", r.sensors.iter().map(|s| s.name.as_str()))?;
    for (i, sensor) in r.sensors.iter().enumerate() {
        for (f, v) in [
            ("mount_deg", sensor.mount_deg),
            ("facing_deg", sensor.facing_deg),
        ] {
            if !v.is_finite() {
                return Err(InvalidConfig::new(
                    format!("robot.sensor[{i}].{f}"),
                    "must be finite",
                ));
            }
        }
        if let Some(range) = sensor.range_m {
            positive(&format!("robot.sensor[{i}].range_m"), range)?;
        }
    }
    Ok(())
}

/// How the robot senses contact: the bump arc and distance, and when it counts as stuck.
fn check_contact(r: &RobotConfig) -> Result<(), InvalidConfig> {
    if !(r.bump.half_arc_deg > 0.0 && r.bump.half_arc_deg <= 180.0) {
        return Err(InvalidConfig::new(
            "robot.bump.half_arc_deg",
            "must lie in (0, 180]",
        ));
    }
    non_negative("robot.bump.contact_distance_m", r.bump.contact_distance_m)?;
    non_negative(
        "robot.stuck.position_tolerance_m",
        r.stuck.position_tolerance_m,
    )?;
    non_negative(
        "robot.stuck.heading_tolerance_deg",
        r.stuck.heading_tolerance_deg,
    )?;
    if r.stuck.cycles < 2 {
        return Err(InvalidConfig::new(
            "robot.stuck.cycles",
            "must be at least 2 (a pose is compared with an earlier one)",
        ));
    }
    Ok(())
}

/// Checks that an agent whose learning-rate policy (or a switch's) is `remote` runs on a graph
/// with an external component to serve it: without one, every update would fail.
pub fn validate_agent_graph(
    agent: &Loaded<AgentConfig>,
    graph: &lida_graph::Graph,
) -> Result<(), ConfigError> {
    if graph.externals().next().is_some() {
        return Ok(());
    }
    let sms = &agent.config.sms;
    let remote = std::iter::once(("sms.learning_rate".to_owned(), sms.learning_rate.as_ref()))
        .chain(sms.switch.iter().enumerate().map(|(i, s)| {
            (
                format!("sms.switch[{i}].learning_rate"),
                Some(&s.learning_rate),
            )
        }))
        .find(|(_, lr)| lr.is_some_and(|lr| lr.policy == "remote"));
    match remote {
        Some((path, _)) => Err(agent.locate(&InvalidConfig::new(
            format!("{path}.policy"),
            "a remote policy needs its server, an external component of the graph: run with \
             --graph G.toml that declares it (e.g. agent_configs/graphs/python_policy.toml)",
        ))),
        None => Ok(()),
    }
}
