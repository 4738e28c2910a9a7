//! The paths a `set` table addresses, and a world's events and regimes resolved against it.
//!
//! Paths (`<name|*>`: one item by its name, or every item of the list):
//!
//! | path | value |
//! |---|---|
//! | `box.<name\|*>.mass` | number > 0 (kg) |
//! | `box.<name\|*>.friction`, `.linear_damping`, `.angular_damping`, `.ground_friction` | number ≥ 0 |
//! | `arena.wall_friction` | number ≥ 0 |
//! | `robot.forward_speed` | number ≥ 0 (m/s) |
//! | `robot.turn_gain` | finite number (−1 mirrors every turn) |
//! | `robot.command.<name\|*>.turn_deg` | number in [−180, 180] |
//! | `robot.command.<name\|*>.forward` | true or false |
//! | `robot.sensing.flip_probability` | number in [0, 1] |
//! | `robot.sensor.<name\|*>.enabled` | true or false |
//! | `robot.sensor.<name\|*>.range_m` | number > 0 (m) |
//!
//! [`Setting::parse`] is the one place a path and its value are checked (validation and the
//! environment both call it, through [`Changes::compile`]). Within one table, `*` entries
//! apply before named ones, so that a named entry overrides a `*` one whatever the key order.

use super::change::{SetTable, SetValue};
use super::world::WorldConfig;
use crate::InvalidConfig;

/// A checked value of a path.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Value {
    /// For `enabled`, `forward`.
    Bool(bool),
    /// For every other path.
    Number(f64),
}

impl Value {
    fn number(self) -> f64 {
        match self {
            Value::Number(n) => n,
            Value::Bool(b) => f64::from(u8::from(b)),
        }
    }

    fn flag(self) -> bool {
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

/// The named list a path reaches into.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum List {
    /// A path without a name in it.
    Fixed,
    /// `box.<name|*>`.
    Box,
    /// `robot.command.<name|*>`.
    Command,
    /// `robot.sensor.<name|*>`.
    Sensor,
}

impl List {
    fn prefix(self) -> &'static str {
        match self {
            List::Fixed => "",
            List::Box => "box",
            List::Command => "robot.command",
            List::Sensor => "robot.sensor",
        }
    }

    fn names(self, w: &WorldConfig) -> Vec<&str> {
        match self {
            List::Fixed => Vec::new(),
            List::Box => w.boxes.iter().map(|b| b.name.as_str()).collect(),
            List::Command => w.robot.commands.iter().map(|c| c.name.as_str()).collect(),
            List::Sensor => w.robot.sensors.iter().map(|s| s.name.as_str()).collect(),
        }
    }
}

/// The values a number path accepts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Range {
    Positive,
    NonNegative,
    Finite,
    Probability,
    HalfTurn,
}

impl Range {
    fn holds(self, v: f64) -> bool {
        v.is_finite()
            && match self {
                Range::Positive => v > 0.0,
                Range::NonNegative => v >= 0.0,
                Range::Finite => true,
                Range::Probability => (0.0..=1.0).contains(&v),
                Range::HalfTurn => (-180.0..=180.0).contains(&v),
            }
    }

    fn describe(self) -> &'static str {
        match self {
            Range::Positive => "a finite number > 0",
            Range::NonNegative => "a finite number ≥ 0",
            Range::Finite => "a finite number",
            Range::Probability => "a number in [0, 1]",
            Range::HalfTurn => "a number in [-180, 180]",
        }
    }
}

/// What a path takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Bool,
    Number(Range),
}

/// One settable field: where it is, what it takes, how to read and write it in a config.
struct Field {
    list: List,
    /// The field's name after `<list>.<name|*>.`, or the whole path of a fixed field.
    name: &'static str,
    kind: Kind,
    get: fn(&WorldConfig, usize) -> Value,
    set: fn(&mut WorldConfig, usize, Value),
}

impl Field {
    fn path(&self, item: &str) -> String {
        match self.list {
            List::Fixed => self.name.to_owned(),
            list => format!("{}.{item}.{}", list.prefix(), self.name),
        }
    }
}

/// Every settable field, in the order of the module's table.
const FIELDS: &[Field] = &[
    Field {
        list: List::Box,
        name: "mass",
        kind: Kind::Number(Range::Positive),
        get: |w, i| Value::Number(w.boxes[i].mass),
        set: |w, i, v| w.boxes[i].mass = v.number(),
    },
    Field {
        list: List::Box,
        name: "friction",
        kind: Kind::Number(Range::NonNegative),
        get: |w, i| Value::Number(w.boxes[i].friction),
        set: |w, i, v| w.boxes[i].friction = v.number(),
    },
    Field {
        list: List::Box,
        name: "linear_damping",
        kind: Kind::Number(Range::NonNegative),
        get: |w, i| Value::Number(w.boxes[i].linear_damping),
        set: |w, i, v| w.boxes[i].linear_damping = v.number(),
    },
    Field {
        list: List::Box,
        name: "angular_damping",
        kind: Kind::Number(Range::NonNegative),
        get: |w, i| Value::Number(w.boxes[i].angular_damping),
        set: |w, i, v| w.boxes[i].angular_damping = v.number(),
    },
    Field {
        list: List::Box,
        name: "ground_friction",
        kind: Kind::Number(Range::NonNegative),
        get: |w, i| Value::Number(w.boxes[i].ground_friction),
        set: |w, i, v| w.boxes[i].ground_friction = v.number(),
    },
    Field {
        list: List::Fixed,
        name: "arena.wall_friction",
        kind: Kind::Number(Range::NonNegative),
        get: |w, _| Value::Number(w.arena.wall_friction),
        set: |w, _, v| w.arena.wall_friction = v.number(),
    },
    Field {
        list: List::Fixed,
        name: "robot.forward_speed",
        kind: Kind::Number(Range::NonNegative),
        get: |w, _| Value::Number(w.robot.forward_speed),
        set: |w, _, v| w.robot.forward_speed = v.number(),
    },
    Field {
        list: List::Fixed,
        name: "robot.turn_gain",
        kind: Kind::Number(Range::Finite),
        get: |w, _| Value::Number(w.robot.turn_gain),
        set: |w, _, v| w.robot.turn_gain = v.number(),
    },
    Field {
        list: List::Command,
        name: "turn_deg",
        kind: Kind::Number(Range::HalfTurn),
        get: |w, i| Value::Number(w.robot.commands[i].turn_deg),
        set: |w, i, v| w.robot.commands[i].turn_deg = v.number(),
    },
    Field {
        list: List::Command,
        name: "forward",
        kind: Kind::Bool,
        get: |w, i| Value::Bool(w.robot.commands[i].forward),
        set: |w, i, v| w.robot.commands[i].forward = v.flag(),
    },
    Field {
        list: List::Fixed,
        name: "robot.sensing.flip_probability",
        kind: Kind::Number(Range::Probability),
        get: |w, _| Value::Number(w.robot.sensing.flip_probability),
        set: |w, _, v| w.robot.sensing.flip_probability = v.number(),
    },
    Field {
        list: List::Sensor,
        name: "enabled",
        kind: Kind::Bool,
        get: |w, i| Value::Bool(w.robot.sensors[i].enabled),
        set: |w, i, v| w.robot.sensors[i].enabled = v.flag(),
    },
    Field {
        list: List::Sensor,
        name: "range_m",
        kind: Kind::Number(Range::Positive),
        get: |w, i| {
            let s = &w.robot.sensors[i];
            Value::Number(s.range_m.unwrap_or(w.robot.sensing.range_m))
        },
        set: |w, i, v| w.robot.sensors[i].range_m = Some(v.number()),
    },
];

/// Which items of its list a setting writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Items {
    /// A fixed path (no list), or one item by index.
    One(usize),
    /// `*`: every item.
    All,
}

/// One checked entry of a `set` table.
#[derive(Clone, Copy)]
pub struct Setting {
    field: &'static Field,
    items: Items,
    value: Value,
}

impl std::fmt::Debug for Setting {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let item = match self.items {
            Items::All => "*".to_owned(),
            Items::One(i) => i.to_string(),
        };
        write!(f, "{} = {}", self.field.path(&item), self.value)
    }
}

impl Setting {
    /// Resolves `path = value` against `world`. `at` is the config path of the entry (e.g.
    /// `event[0].set."box.*.mass"`), which every error names.
    pub fn parse(
        world: &WorldConfig,
        at: &str,
        path: &str,
        value: &SetValue,
    ) -> Result<Setting, InvalidConfig> {
        let (field, items) = resolve(world, path).ok_or_else(|| {
            let candidates = all_paths(world);
            let mut e = InvalidConfig::unknown(
                at,
                "world path",
                path,
                candidates.iter().map(String::as_str),
            );
            if *value == SetValue::Table {
                // `robot.turn_gain = -1` unquoted is a table `robot` holding `turn_gain`.
                e.message += "; a path is one quoted key: `\"robot.turn_gain\" = -1`";
            }
            e
        })?;
        let checked = match (field.kind, value) {
            (Kind::Bool, SetValue::Bool(b)) => Ok(Value::Bool(*b)),
            (Kind::Number(range), SetValue::Number(n)) if range.holds(*n) => Ok(Value::Number(*n)),
            (Kind::Number(range), SetValue::Number(n)) => Err(InvalidConfig::new(
                at,
                format!("`{path}` takes {}, got {n}", range.describe()),
            )),
            (kind, other) => Err(wrong_type(world, at, path, field, items, kind, other)),
        }?;
        Ok(Setting {
            field,
            items,
            value: checked,
        })
    }

    /// Writes the value into `world` (the world it was parsed against, or one with the same
    /// names).
    pub fn apply(&self, world: &mut WorldConfig) {
        match self.items {
            Items::One(i) => {
                if self.field.list == List::Fixed || i < self.field.list.names(world).len() {
                    (self.field.set)(world, i, self.value);
                }
            }
            Items::All => {
                for i in 0..self.field.list.names(world).len() {
                    (self.field.set)(world, i, self.value);
                }
            }
        }
    }

    /// Whether it writes every item of a list (`*`).
    pub fn is_wildcard(&self) -> bool {
        self.items == Items::All
    }
}

/// Every entry of a `set` table (at config path `at`), checked, `*` entries first.
pub fn parse_set(
    world: &WorldConfig,
    at: &str,
    set: &SetTable,
) -> Result<Vec<Setting>, InvalidConfig> {
    if set.is_empty() {
        return Err(InvalidConfig::new(at, "sets nothing"));
    }
    let mut settings = set
        .iter()
        .map(|(path, value)| Setting::parse(world, &format!("{at}.\"{path}\""), path, value))
        .collect::<Result<Vec<_>, _>>()?;
    settings.sort_by_key(|s| !s.is_wildcard());
    Ok(settings)
}

/// The field and items `path` names in `world`, if any.
fn resolve(world: &WorldConfig, path: &str) -> Option<(&'static Field, Items)> {
    FIELDS.iter().find_map(|field| {
        if field.list == List::Fixed {
            return (path == field.name).then_some((field, Items::One(0)));
        }
        let rest = path.strip_prefix(field.list.prefix())?.strip_prefix('.')?;
        let (item, name) = rest.split_once('.')?;
        if name != field.name {
            return None;
        }
        if item == "*" {
            return Some((field, Items::All));
        }
        let index = field.list.names(world).iter().position(|n| *n == item)?;
        Some((field, Items::One(index)))
    })
}

/// Every path `world` accepts, for "did you mean".
pub fn all_paths(world: &WorldConfig) -> Vec<String> {
    let mut paths = Vec::new();
    for field in FIELDS {
        if field.list == List::Fixed {
            paths.push(field.name.to_owned());
            continue;
        }
        paths.push(field.path("*"));
        for name in field.list.names(world) {
            paths.push(field.path(name));
        }
    }
    paths
}

/// The error of a value of the wrong type, suggesting the value most likely meant: the same
/// value in the right type where there is one (`"1000"` → `1000`, `1` → `true`), else the
/// world's own value at that path.
fn wrong_type(
    world: &WorldConfig,
    at: &str,
    path: &str,
    field: &Field,
    items: Items,
    kind: Kind,
    value: &SetValue,
) -> InvalidConfig {
    let expected = match kind {
        Kind::Bool => "true or false",
        Kind::Number(range) => range.describe(),
    };
    let converted = match (kind, value) {
        (Kind::Bool, SetValue::Number(n)) => Some(Value::Bool(*n != 0.0)),
        (Kind::Bool, SetValue::Text(s)) => match s.trim().to_ascii_lowercase().as_str() {
            "true" | "yes" | "on" | "1" => Some(Value::Bool(true)),
            "false" | "no" | "off" | "0" => Some(Value::Bool(false)),
            _ => None,
        },
        (Kind::Number(range), SetValue::Text(s)) => s
            .trim()
            .parse()
            .ok()
            .filter(|n| range.holds(*n))
            .map(Value::Number),
        _ => None,
    };
    let index = match items {
        Items::One(i) => Some(i),
        Items::All => (!field.list.names(world).is_empty()).then_some(0),
    };
    let meant = converted
        .or_else(|| index.map(|i| (field.get)(world, i)))
        .unwrap_or(match kind {
            Kind::Bool => Value::Bool(true),
            Kind::Number(_) => Value::Number(1.0),
        });
    InvalidConfig::new(
        at,
        format!("`{path}` takes {expected}, got {}", value.kind()),
    )
    .with_suggestion(format!("\"{path}\" = {meant}"))
}

#[cfg(test)]
mod tests;
