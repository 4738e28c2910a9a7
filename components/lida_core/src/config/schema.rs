//! The world schema: every number and flag of a world file in one table ([`FIELDS`]) — where
//! it is, what it takes, whether a `set` (an `[[event]]`, a `[[regime]]`) may change it during
//! a run, and what the running world must redo when it does ([`Live`]). Config validation and
//! `World::new`'s guard check a world against it ([`check_fields`], through
//! `check_world`), `set` tables and sweep axes resolve their paths in it (`setting.rs`), and
//! the environment's `Scene::retune` dispatches on its [`Live`] hooks. A field added to a world
//! file is one row here.

use super::world::WorldConfig;
use crate::InvalidConfig;

/// A value of a field.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Value {
    /// A flag.
    Bool(bool),
    /// A number (counts too).
    Number(f64),
}

impl Value {
    pub(crate) fn number(self) -> f64 {
        match self {
            Value::Number(n) => n,
            Value::Bool(b) => f64::from(u8::from(b)),
        }
    }

    pub(crate) fn flag(self) -> bool {
        match self {
            Value::Bool(b) => b,
            Value::Number(n) => n != 0.0,
        }
    }
}

impl std::fmt::Display for Value {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Value::Bool(b) => write!(f, "{b}"),
            Value::Number(n) => write!(f, "{n}"),
        }
    }
}

/// The list of named items a field belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum List {
    /// A field outside any list (`arena.width`).
    Fixed,
    /// `[[wall]]` (no names: not settable).
    Wall,
    /// `[[box]]`.
    Box,
    /// `[[robot.command]]`.
    Command,
    /// `[[robot.sensor]]`.
    Sensor,
}

impl List {
    /// The prefix of its paths in a `set` table (`box` in `box.<name|*>.mass`).
    pub fn prefix(self) -> &'static str {
        match self {
            List::Fixed => "",
            List::Wall => "wall",
            List::Box => "box",
            List::Command => "robot.command",
            List::Sensor => "robot.sensor",
        }
    }

    /// How many items `w` has.
    pub fn len(self, w: &WorldConfig) -> usize {
        match self {
            List::Fixed => 1,
            List::Wall => w.walls.len(),
            List::Box => w.boxes.len(),
            List::Command => w.robot.commands.len(),
            List::Sensor => w.robot.sensors.len(),
        }
    }

    /// The items' names in `w` (walls have none).
    pub fn names(self, w: &WorldConfig) -> Vec<&str> {
        match self {
            List::Fixed | List::Wall => Vec::new(),
            List::Box => w.boxes.iter().map(|b| b.name.as_str()).collect(),
            List::Command => w.robot.commands.iter().map(|c| c.name.as_str()).collect(),
            List::Sensor => w.robot.sensors.iter().map(|s| s.name.as_str()).collect(),
        }
    }
}

/// The values a number field takes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Range {
    /// Finite, > 0.
    Positive,
    /// Finite, ≥ 0.
    NonNegative,
    /// Finite.
    Finite,
    /// In [0, 1].
    Probability,
    /// In [−180, 180] (degrees).
    HalfTurn,
    /// In (0, 180] (degrees).
    HalfArc,
    /// An integer ≥ the bound.
    AtLeast(u32),
}

impl Range {
    /// Whether `v` is in range.
    pub fn holds(self, v: f64) -> bool {
        v.is_finite()
            && match self {
                Range::Positive => v > 0.0,
                Range::NonNegative => v >= 0.0,
                Range::Finite => true,
                Range::Probability => (0.0..=1.0).contains(&v),
                Range::HalfTurn => (-180.0..=180.0).contains(&v),
                Range::HalfArc => v > 0.0 && v <= 180.0,
                Range::AtLeast(min) => v >= f64::from(min) && v.fract() == 0.0,
            }
    }

    /// The range in words.
    pub fn describe(self) -> String {
        match self {
            Range::Positive => "a finite number > 0".into(),
            Range::NonNegative => "a finite number ≥ 0".into(),
            Range::Finite => "a finite number".into(),
            Range::Probability => "a number in [0, 1]".into(),
            Range::HalfTurn => "a number in [-180, 180]".into(),
            Range::HalfArc => "a number in (0, 180]".into(),
            Range::AtLeast(min) => format!("an integer ≥ {min}"),
        }
    }
}

/// What a field takes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kind {
    /// `true` or `false`.
    Bool,
    /// A number in its range.
    Number(Range),
}

/// What the running world redoes when a `set` changes a field mid-run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Live {
    /// Not settable during a run: used when the world is built.
    Fixed,
    /// The box's collider mass.
    BoxMass,
    /// The box's collider friction.
    BoxFriction,
    /// The box body's linear damping.
    BoxLinearDamping,
    /// The box body's angular damping.
    BoxAngularDamping,
    /// The ground's friction on the boxes (rebuilt).
    GroundFriction,
    /// The walls' collider friction.
    WallFriction,
    /// The robot's motions (speed and turn of each command), rebuilt from the config.
    Motions,
    /// The distance sensors, rebuilt from the config.
    Sensors,
    /// Read from the config at every step.
    PerStep,
}

/// One field of a world file.
pub struct Field {
    /// Its list.
    pub list: List,
    /// Its name after `<list>[i].` (or `<list>.<name|*>.` in a `set`), or its whole path.
    pub name: &'static str,
    /// What it takes.
    pub kind: Kind,
    /// What a change mid-run redoes ([`Live::Fixed`]: it cannot be set).
    pub live: Live,
    pub(crate) get: fn(&WorldConfig, usize) -> Value,
    pub(crate) set: fn(&mut WorldConfig, usize, Value),
}

impl Field {
    /// How many items `w` has of its list (1 for a field outside any list).
    pub fn items(&self, w: &WorldConfig) -> usize {
        self.list.len(w)
    }

    /// Whether a `set` may change it during a run.
    pub fn settable(&self) -> bool {
        self.live != Live::Fixed
    }

    /// Its path in a `set` table for `item` (a name or `*`).
    pub fn set_path(&self, item: &str) -> String {
        match self.list {
            List::Fixed => self.name.to_owned(),
            list => format!("{}.{item}.{}", list.prefix(), self.name),
        }
    }

    /// Its path in a world file, of item `index` (`box[2].mass`).
    pub fn config_path(&self, index: usize) -> String {
        match self.list {
            List::Fixed => self.name.to_owned(),
            list => format!("{}[{index}].{}", list.prefix(), self.name),
        }
    }

    /// Its value of item `index` in `w` as a number (a flag: 0 or 1).
    pub fn number(&self, w: &WorldConfig, index: usize) -> f64 {
        (self.get)(w, index).number()
    }

    /// Writes `value` (a flag: non-zero is `true`) into item `index` of `w`, unchecked.
    pub fn write(&self, w: &mut WorldConfig, index: usize, value: f64) {
        let value = match self.kind {
            Kind::Bool => Value::Bool(value != 0.0),
            Kind::Number(_) => Value::Number(value),
        };
        (self.set)(w, index, value);
    }
}

/// A number field (`as` converts counts).
macro_rules! number {
    ($list:ident, $name:literal, $range:expr, $live:ident, |$w:ident, $i:pat_param| $place:expr) => {
        Field {
            list: List::$list,
            name: $name,
            kind: Kind::Number($range),
            live: Live::$live,
            get: |$w, $i| Value::Number($place as f64),
            set: |$w, $i, v| $place = v.number() as _,
        }
    };
}

/// A flag field.
macro_rules! flag {
    ($list:ident, $name:literal, $live:ident, |$w:ident, $i:pat_param| $place:expr) => {
        Field {
            list: List::$list,
            name: $name,
            kind: Kind::Bool,
            live: Live::$live,
            get: |$w, $i| Value::Bool($place),
            set: |$w, $i, v| $place = v.flag(),
        }
    };
}

use Range::{AtLeast, Finite, HalfArc, HalfTurn, NonNegative, Positive, Probability};

/// Every number and flag of a world file, in the order a reader meets them.
#[allow(clippy::unnecessary_cast)] // the rows' getters and setters are written alike
pub const FIELDS: &[Field] = &[
    number!(Fixed, "time.step_s", Positive, Fixed, |w, _| w.time.step_s),
    number!(Fixed, "time.substeps", AtLeast(1), Fixed, |w, _| w
        .time
        .substeps),
    number!(Fixed, "arena.width", Positive, Fixed, |w, _| w.arena.width),
    number!(Fixed, "arena.height", Positive, Fixed, |w, _| w
        .arena
        .height),
    number!(Fixed, "arena.wall_thickness", Positive, Fixed, |w, _| w
        .arena
        .wall_thickness),
    number!(
        Fixed,
        "arena.wall_friction",
        NonNegative,
        WallFriction,
        |w, _| w.arena.wall_friction
    ),
    number!(Wall, "x", Finite, Fixed, |w, i| w.walls[i].x),
    number!(Wall, "y", Finite, Fixed, |w, i| w.walls[i].y),
    number!(Wall, "width", Positive, Fixed, |w, i| w.walls[i].width),
    number!(Wall, "height", Positive, Fixed, |w, i| w.walls[i].height),
    number!(Wall, "rotation_deg", Finite, Fixed, |w, i| w.walls[i]
        .rotation_deg),
    number!(Box, "width", Positive, Fixed, |w, i| w.boxes[i].width),
    number!(Box, "height", Positive, Fixed, |w, i| w.boxes[i].height),
    number!(Box, "mass", Positive, BoxMass, |w, i| w.boxes[i].mass),
    number!(Box, "friction", NonNegative, BoxFriction, |w, i| w.boxes[i]
        .friction),
    number!(
        Box,
        "linear_damping",
        NonNegative,
        BoxLinearDamping,
        |w, i| w.boxes[i].linear_damping
    ),
    number!(
        Box,
        "angular_damping",
        NonNegative,
        BoxAngularDamping,
        |w, i| w.boxes[i].angular_damping
    ),
    number!(
        Box,
        "ground_friction",
        NonNegative,
        GroundFriction,
        |w, i| w.boxes[i].ground_friction
    ),
    number!(Box, "pose.x", Finite, Fixed, |w, i| w.boxes[i].pose.x),
    number!(Box, "pose.y", Finite, Fixed, |w, i| w.boxes[i].pose.y),
    number!(Box, "pose.heading_deg", Finite, Fixed, |w, i| w.boxes[i]
        .pose
        .heading_deg),
    number!(Fixed, "robot.radius", Positive, Fixed, |w, _| w
        .robot
        .radius),
    number!(Fixed, "robot.mass", Positive, Fixed, |w, _| w.robot.mass),
    number!(Fixed, "robot.friction", NonNegative, Fixed, |w, _| w
        .robot
        .friction),
    number!(Fixed, "robot.pose.x", Finite, Fixed, |w, _| w.robot.pose.x),
    number!(Fixed, "robot.pose.y", Finite, Fixed, |w, _| w.robot.pose.y),
    number!(Fixed, "robot.pose.heading_deg", Finite, Fixed, |w, _| w
        .robot
        .pose
        .heading_deg),
    number!(
        Fixed,
        "robot.forward_speed",
        NonNegative,
        Motions,
        |w, _| w.robot.forward_speed
    ),
    number!(Fixed, "robot.turn_gain", Finite, Motions, |w, _| w
        .robot
        .turn_gain),
    number!(Command, "turn_deg", HalfTurn, Motions, |w, i| w
        .robot
        .commands[i]
        .turn_deg),
    flag!(Command, "forward", Motions, |w, i| w.robot.commands[i]
        .forward),
    number!(Fixed, "robot.sensing.fov_deg", Positive, Fixed, |w, _| w
        .robot
        .sensing
        .fov_deg),
    number!(Fixed, "robot.sensing.range_m", Positive, Fixed, |w, _| w
        .robot
        .sensing
        .range_m),
    number!(Fixed, "robot.sensing.near_m", Positive, Fixed, |w, _| w
        .robot
        .sensing
        .near_m),
    number!(Fixed, "robot.sensing.far_m", Positive, Fixed, |w, _| w
        .robot
        .sensing
        .far_m),
    number!(
        Fixed,
        "robot.sensing.rays_per_sensor",
        AtLeast(1),
        Fixed,
        |w, _| w.robot.sensing.rays_per_sensor
    ),
    number!(
        Fixed,
        "robot.sensing.flip_probability",
        Probability,
        PerStep,
        |w, _| w.robot.sensing.flip_probability
    ),
    number!(Sensor, "mount_deg", Finite, Fixed, |w, i| w.robot.sensors
        [i]
        .mount_deg),
    number!(Sensor, "facing_deg", Finite, Fixed, |w, i| w.robot.sensors
        [i]
        .facing_deg),
    flag!(Sensor, "enabled", Sensors, |w, i| w.robot.sensors[i]
        .enabled),
    // Optional: unset, a sensor reaches `robot.sensing.range_m` (read and checked as that).
    Field {
        list: List::Sensor,
        name: "range_m",
        kind: Kind::Number(Positive),
        live: Live::Sensors,
        get: |w, i| {
            let s = &w.robot.sensors[i];
            Value::Number(s.range_m.unwrap_or(w.robot.sensing.range_m))
        },
        set: |w, i, v| w.robot.sensors[i].range_m = Some(v.number()),
    },
    number!(Fixed, "robot.bump.half_arc_deg", HalfArc, Fixed, |w, _| w
        .robot
        .bump
        .half_arc_deg),
    number!(
        Fixed,
        "robot.bump.contact_distance_m",
        NonNegative,
        Fixed,
        |w, _| w.robot.bump.contact_distance_m
    ),
    number!(
        Fixed,
        "robot.stuck.position_tolerance_m",
        NonNegative,
        Fixed,
        |w, _| w.robot.stuck.position_tolerance_m
    ),
    number!(
        Fixed,
        "robot.stuck.heading_tolerance_deg",
        NonNegative,
        Fixed,
        |w, _| w.robot.stuck.heading_tolerance_deg
    ),
    number!(Fixed, "robot.stuck.cycles", AtLeast(2), Fixed, |w, _| w
        .robot
        .stuck
        .cycles),
];

/// The refusal of `value` for a field of `kind`, as every source of a value words it (a
/// world file, an event, a regime, a sweep axis): "takes <range>, got <value>".
pub fn out_of_range(range: Range, value: f64) -> String {
    format!("takes {}, got {value}", range.describe())
}

/// Checks every field of `w` against its range; the first value out of range is the error,
/// at its path in the world file.
pub fn check_fields(w: &WorldConfig) -> Result<(), InvalidConfig> {
    for field in FIELDS {
        let Kind::Number(range) = field.kind else {
            continue;
        };
        for index in 0..field.list.len(w) {
            let value = field.number(w, index);
            if !range.holds(value) {
                let path = field.config_path(index);
                return Err(InvalidConfig::new(path, out_of_range(range, value)));
            }
        }
    }
    Ok(())
}
