//! Whether a world can be run: every field in its range ([`super::schema`]'s table), then what
//! no single field says — unique names, how many commands and sensors, the sensing distances'
//! order, poses inside the arena — and last the events and regimes. The one check of a world:
//! config validation and `World::new` both call [`check_world`].

use super::change::Changes;
use super::schema::check_fields;
use super::world::WorldConfig;
use crate::InvalidConfig;
use crate::bits::MAX_SENSORS;

/// Every check of a world config; the first failure is the one reported.
pub fn check_world(w: &WorldConfig) -> Result<(), InvalidConfig> {
    check_fields(w)?;
    unique_names("box", w.boxes.iter().map(|b| b.name.as_str()))?;
    for (i, b) in w.boxes.iter().enumerate() {
        inside(&format!("box[{i}].pose"), w, b.pose.x, b.pose.y)?;
    }
    inside("robot.pose", w, w.robot.pose.x, w.robot.pose.y)?;
    check_lists(w)?;
    check_sensing(w)?;
    // Events and regimes last: their paths name the boxes, commands and sensors above.
    Changes::compile(w).map(drop)
}

/// The robot's commands (1 to 64) and sensors (at most [`MAX_SENSORS`]), uniquely named.
fn check_lists(w: &WorldConfig) -> Result<(), InvalidConfig> {
    let r = &w.robot;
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
    if r.sensors.len() > MAX_SENSORS {
        return Err(InvalidConfig::new(
            "robot.sensor",
            format!("at most {MAX_SENSORS} sensors fit in a sensor frame"),
        ));
    }
    unique_names("robot.sensor", r.sensors.iter().map(|s| s.name.as_str()))
}

/// The shared sensing distances: near < far ≤ range.
fn check_sensing(w: &WorldConfig) -> Result<(), InvalidConfig> {
    let s = &w.robot.sensing;
    if s.far_m <= s.near_m {
        return Err(InvalidConfig::new(
            "robot.sensing.far_m",
            format!("must exceed near_m ({})", s.near_m),
        ));
    }
    if s.range_m < s.far_m {
        return Err(InvalidConfig::new(
            "robot.sensing.range_m",
            format!("must be at least far_m ({})", s.far_m),
        ));
    }
    Ok(())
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
