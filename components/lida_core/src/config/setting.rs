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
//! The paths, their types and ranges are the world schema's settable rows
//! ([`super::schema::FIELDS`]). [`Setting::parse`] is the one place a path and its value are
//! checked (validation and the environment both call it, through [`Changes::compile`]). Within one table, `*` entries
//! apply before named ones, so that a named entry overrides a `*` one whatever the key order.

use super::change::{SetTable, SetValue};
use super::schema::{FIELDS, Field, Kind, List, Value, out_of_range};
use super::world::WorldConfig;
use crate::InvalidConfig;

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
        write!(f, "{} = {}", self.field.set_path(&item), self.value)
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
                format!("`{path}` {}", out_of_range(range, *n)),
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
    FIELDS.iter().filter(|f| f.settable()).find_map(|field| {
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
    for field in FIELDS.iter().filter(|f| f.settable()) {
        if field.list == List::Fixed {
            paths.push(field.name.to_owned());
            continue;
        }
        paths.push(field.set_path("*"));
        for name in field.list.names(world) {
            paths.push(field.set_path(name));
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
        Kind::Bool => "true or false".to_owned(),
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
