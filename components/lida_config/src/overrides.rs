//! Overrides: values set at dotted paths of an agent's or a world's merged TOML table before it
//! is deserialized, so an overridden value goes through the same parsing and validation as one
//! written in the file (a sweep's axes are such overrides).
//!
//! A path is keys separated by dots (`sms.learning_rate.params.theta`). Over an array of tables
//! a segment picks elements: `*` every element, a number the element at that index, any other
//! name the element whose `name` field equals it (`box.box_left.mass`). A missing key is added
//! (with the tables on its way): whether the typed config accepts it is deserialization's call,
//! which names the field.

use crate::error::ConfigError;
use std::path::Path;
use toml::{Table, Value};

/// One value to set at a dotted path of a config.
#[derive(Clone, Debug, PartialEq)]
pub struct Override {
    /// The dotted path, e.g. `sms.initial_q` or `box.*.mass`.
    pub path: String,
    /// The value to put there.
    pub value: Value,
}

impl Override {
    /// An override of `path` with `value`.
    pub fn new(path: impl Into<String>, value: impl Into<Value>) -> Self {
        Self {
            path: path.into(),
            value: value.into(),
        }
    }
}

/// Applies every override to `table`, in order; `file` names the config in errors.
pub(crate) fn apply(
    table: &mut Table,
    overrides: &[Override],
    file: &Path,
) -> Result<(), ConfigError> {
    for o in overrides {
        let segments: Vec<&str> = o.path.split('.').collect();
        if segments.iter().any(|s| s.is_empty()) {
            return Err(error(file, o, "an empty segment in the path".into()));
        }
        set_in_table(table, &segments, &o.value).map_err(|m| error(file, o, m))?;
    }
    Ok(())
}

fn error(file: &Path, o: &Override, message: String) -> ConfigError {
    ConfigError {
        field: Some(o.path.clone()),
        message: format!("cannot override: {message}"),
        ..ConfigError::file(file, "")
    }
}

/// Sets `value` at `path` (non-empty) below `table`.
fn set_in_table(table: &mut Table, path: &[&str], value: &Value) -> Result<(), String> {
    let (first, rest) = path.split_first().ok_or("an empty path")?;
    if rest.is_empty() {
        table.insert((*first).to_owned(), value.clone());
        return Ok(());
    }
    let next = table
        .entry((*first).to_owned())
        .or_insert_with(|| Value::Table(Table::new()));
    set_in_value(next, first, rest, value)
}

/// Sets `value` at `path` below `current`, which was reached by the key `key`.
fn set_in_value(
    current: &mut Value,
    key: &str,
    path: &[&str],
    value: &Value,
) -> Result<(), String> {
    match current {
        Value::Table(t) => set_in_table(t, path, value),
        Value::Array(items) => {
            let (selector, rest) = path.split_first().ok_or("an empty path")?;
            if rest.is_empty() {
                return Err(format!(
                    "`{key}` is an array: name a field of its elements (`{key}.{selector}.<field>`)"
                ));
            }
            let picked = select(items, selector).map_err(|m| format!("`{key}`: {m}"))?;
            for item in picked {
                set_in_value(item, selector, rest, value)?;
            }
            Ok(())
        }
        other => Err(format!("`{key}` is a {}, not a table", other.type_str())),
    }
}

/// The elements of an array `selector` picks: `*` all, an index one, a name the one so named.
fn select<'a>(items: &'a mut [Value], selector: &str) -> Result<Vec<&'a mut Value>, String> {
    if selector == "*" {
        if items.is_empty() {
            return Err("`*` over an empty array".into());
        }
        return Ok(items.iter_mut().collect());
    }
    if let Ok(index) = selector.parse::<usize>() {
        let len = items.len();
        return items
            .get_mut(index)
            .map(|v| vec![v])
            .ok_or_else(|| format!("no element {index} (the array has {len})"));
    }
    let names: Vec<String> = items
        .iter()
        .filter_map(name_of)
        .map(str::to_owned)
        .collect();
    match items.iter_mut().find(|v| name_of(v) == Some(selector)) {
        Some(v) => Ok(vec![v]),
        None => Err(
            match crate::error::did_you_mean(selector, names.iter().map(String::as_str)) {
                Some(s) => format!("no element named `{selector}` (did you mean `{s}`?)"),
                None => format!(
                    "no element named `{selector}`; the names are: {}",
                    names.join(", ")
                ),
            },
        ),
    }
}

fn name_of(v: &Value) -> Option<&str> {
    v.as_table()?.get("name")?.as_str()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table() -> Table {
        "[sms]\ninitial_q = 0.0\nlearning_rate = { policy = \"dynamic\", params = { theta = 1.0 } }\n\
         [[box]]\nname = \"a\"\nmass = 0.1\n[[box]]\nname = \"b\"\nmass = 0.1\n"
            .parse()
            .unwrap()
    }

    fn applied(overrides: &[Override]) -> Result<Table, ConfigError> {
        let mut t = table();
        apply(&mut t, overrides, Path::new("x.toml")).map(|()| t)
    }

    #[test]
    fn keys_stars_names_and_indices_reach_their_values() {
        let t = applied(&[
            Override::new("sms.learning_rate.params.theta", 0.01),
            Override::new("box.*.mass", 0.2),
            Override::new("box.b.mass", 0.3),
            Override::new("box.0.friction", 0.7),
        ])
        .unwrap();
        assert_eq!(
            t["sms"]["learning_rate"]["params"]["theta"],
            Value::Float(0.01)
        );
        assert_eq!(t["box"][0]["mass"], Value::Float(0.2));
        assert_eq!(t["box"][1]["mass"], Value::Float(0.3));
        assert_eq!(t["box"][0]["friction"], Value::Float(0.7));
        assert!(t["box"][1].get("friction").is_none());
    }

    #[test]
    fn a_bad_path_names_the_override_and_what_is_wrong() {
        let e = applied(&[Override::new("box.c.mass", 1.0)]).unwrap_err();
        assert_eq!(e.field.as_deref(), Some("box.c.mass"));
        assert!(e.message.contains("no element named `c`"), "{e}");
        let e = applied(&[Override::new("sms.initial_q.x", 1.0)]).unwrap_err();
        assert!(e.message.contains("`initial_q` is a float"), "{e}");
        let e = applied(&[Override::new("box.mass", 1.0)]).unwrap_err();
        assert!(e.message.contains("`box` is an array"), "{e}");
        let e = applied(&[Override::new("sms..x", 1.0)]).unwrap_err();
        assert!(e.message.contains("empty segment"), "{e}");
    }

    /// A shipped config of the checkout.
    fn shipped(name: &str) -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../..")
            .join(name)
    }

    #[test]
    fn the_loader_parses_and_checks_an_overridden_value_like_a_written_one() {
        let dynamic = shipped("agent_configs/dynamic.toml");
        let theta = [Override::new("sms.learning_rate.params.theta", 0.0)];
        let agent = crate::load_agent_with(&dynamic, &theta).unwrap();
        let rate = agent.config.sms.learning_rate.unwrap();
        assert_eq!(rate.params["theta"], 0.0);
        let bad = [Override::new("sms.gamma", "high")];
        let e = crate::load_agent_with(&dynamic, &bad).unwrap_err();
        assert_eq!(e.field.as_deref(), Some("sms.gamma"), "{e}");
        assert!(
            e.file.ends_with("agent_configs/base.toml") && e.line.is_some(),
            "{e}"
        );
        let world = shipped("world_configs/paper_arena.toml");
        let heavy = [Override::new("box.box_middle.mass", 0.4)];
        let w = crate::load_world_with(&world, &heavy).unwrap();
        let masses: Vec<f64> = w.config.boxes.iter().map(|b| b.mass).collect();
        assert_eq!(masses, [0.1, 0.4, 0.1]);
    }
}
