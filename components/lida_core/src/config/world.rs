//! The world: arena, walls, boxes, the robot, its sensors and its motor commands, and how
//! they change during a run (`[[event]]`, `[[regime]]`: see `change.rs`).
//!
//! Fields added after the paper's world have defaults that change nothing, and are not
//! written out when they hold them, so a world without them serializes as it always did.

use super::change::{EventConfig, RegimeConfig};
use serde::{Deserialize, Serialize};

fn one() -> f64 {
    1.0
}

fn is_one(v: &f64) -> bool {
    *v == 1.0
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

fn yes() -> bool {
    true
}

fn is_true(v: &bool) -> bool {
    *v
}

/// A whole world file (`world_configs/*.toml`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorldConfig {
    /// Virtual time.
    pub time: TimeConfig,
    /// The arena and its boundary walls.
    pub arena: ArenaConfig,
    /// Extra static walls inside the arena (`[[wall]]`).
    #[serde(default, rename = "wall")]
    pub walls: Vec<WallConfig>,
    /// The movable boxes (`[[box]]`), any number.
    #[serde(default, rename = "box")]
    pub boxes: Vec<BoxConfig>,
    /// The robot.
    pub robot: RobotConfig,
    /// Changes from a point of the run on (`[[event]]`), in the order written.
    #[serde(default, rename = "event", skip_serializing_if = "Vec::is_empty")]
    pub events: Vec<EventConfig>,
    /// Markov switches between the world's values and others (`[[regime]]`).
    #[serde(default, rename = "regime", skip_serializing_if = "Vec::is_empty")]
    pub regimes: Vec<RegimeConfig>,
}

/// Virtual time of one step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeConfig {
    /// Duration of one step (one sensory cycle) in seconds of virtual time.
    pub step_s: f64,
    /// Physics substeps per step.
    pub substeps: u32,
}

/// The arena: a rectangle from (0, 0) to (width, height), closed by four static walls.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArenaConfig {
    /// Inner width in metres (x).
    pub width: f64,
    /// Inner height in metres (y).
    pub height: f64,
    /// Thickness of the boundary walls in metres.
    pub wall_thickness: f64,
    /// Coulomb friction coefficient of walls.
    pub wall_friction: f64,
}

/// A static wall segment: a rectangle centred at (x, y).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallConfig {
    /// Centre x in metres.
    pub x: f64,
    /// Centre y in metres.
    pub y: f64,
    /// Extent along its own x axis in metres.
    pub width: f64,
    /// Extent along its own y axis in metres.
    pub height: f64,
    /// Rotation in degrees.
    #[serde(default)]
    pub rotation_deg: f64,
}

/// A movable box.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxConfig {
    /// Name, used in metrics and logs.
    pub name: String,
    /// Side along its own x axis in metres.
    pub width: f64,
    /// Side along its own y axis in metres.
    pub height: f64,
    /// Mass in kilograms.
    pub mass: f64,
    /// Coulomb friction coefficient of its sides.
    pub friction: f64,
    /// Linear damping: the ground friction of a top-down world, in 1/s.
    pub linear_damping: f64,
    /// Angular damping: the ground's resistance to spinning, in 1/s.
    pub angular_damping: f64,
    /// Coulomb friction coefficient between the box and the ground (0, the default: none, the
    /// ground is the damping alone). Unlike damping it has a static part: a box the robot
    /// pushes with less than `ground_friction × mass × 9.81 N` does not move.
    #[serde(default, skip_serializing_if = "super::is_zero")]
    pub ground_friction: f64,
    /// Initial pose.
    pub pose: PoseConfig,
}

/// A pose in a config file.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseConfig {
    /// x in metres.
    pub x: f64,
    /// y in metres.
    pub y: f64,
    /// Heading in degrees, counter-clockwise from +x.
    #[serde(default)]
    pub heading_deg: f64,
}

/// The two-wheeled robot: a disc.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotConfig {
    /// Radius in metres.
    pub radius: f64,
    /// Mass in kilograms.
    pub mass: f64,
    /// Coulomb friction coefficient of its body.
    pub friction: f64,
    /// Initial pose.
    pub pose: PoseConfig,
    /// Forward speed in m/s while a forward command runs.
    pub forward_speed: f64,
    /// Multiplies every command's turn (default 1; −1 mirrors every turn, left for right).
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub turn_gain: f64,
    /// The motor commands, in order (`[[robot.command]]`).
    #[serde(rename = "command")]
    pub commands: Vec<CommandConfig>,
    /// Geometry shared by the distance sensors.
    pub sensing: SensingConfig,
    /// The distance sensors, in bit order (`[[robot.sensor]]`).
    #[serde(rename = "sensor")]
    pub sensors: Vec<SensorConfig>,
    /// The front touch sensor.
    pub bump: BumpConfig,
    /// The stuck sensor.
    pub stuck: StuckConfig,
}

/// A motor command: drive forward for one step, or turn in place by an angle within one step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CommandConfig {
    /// Name used by agent configs (e.g. `forward`, `left_13`).
    pub name: String,
    /// Drive forward at the robot's forward speed for the step.
    #[serde(default)]
    pub forward: bool,
    /// Turn in place by this many degrees within the step (positive: left, counter-clockwise).
    #[serde(default)]
    pub turn_deg: f64,
}

/// Geometry shared by all distance sensors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensingConfig {
    /// Field of view of one sensor in degrees.
    pub fov_deg: f64,
    /// Maximum detection range in metres, measured from the robot's rim.
    pub range_m: f64,
    /// Upper bound of the NEAR zone in metres: NEAR is [0, near_m).
    pub near_m: f64,
    /// Upper bound of the FAR zone in metres: FAR is [near_m, far_m).
    pub far_m: f64,
    /// Rays cast across each sensor's field of view (evenly spread, edges included).
    pub rays_per_sensor: u32,
    /// Probability that each sensory bit (every distance sensor's, bump and stuck) reads
    /// flipped in a cycle, drawn from a seeded stream (default 0: none).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub flip_probability: f64,
}

/// One distance sensor, mounted on the rim of the robot.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorConfig {
    /// Name; its bits are `<name>.near` and `<name>.far`.
    pub name: String,
    /// Where on the rim it sits, in degrees from the heading (positive: left).
    pub mount_deg: f64,
    /// Which way it looks, in degrees from the heading (positive: left).
    pub facing_deg: f64,
    /// Whether it works (default true); a disabled sensor sees nothing: no range, bits off.
    #[serde(default = "yes", skip_serializing_if = "is_true")]
    pub enabled: bool,
    /// Its own detection range in metres from the rim, instead of `robot.sensing.range_m`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub range_m: Option<f64>,
}

/// The front touch sensor.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BumpConfig {
    /// Half-width of the front arc that senses touch, in degrees from the heading.
    pub half_arc_deg: f64,
    /// Gap in metres under which a body counts as touching.
    pub contact_distance_m: f64,
}

/// The stuck sensor: fires when position and heading stay the same over consecutive cycles.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StuckConfig {
    /// Largest position change in metres that counts as "the same".
    pub position_tolerance_m: f64,
    /// Largest heading change in degrees that counts as "the same".
    pub heading_tolerance_deg: f64,
    /// Number of consecutive sensory cycles whose poses must agree (2: this one and the last).
    pub cycles: u32,
}
