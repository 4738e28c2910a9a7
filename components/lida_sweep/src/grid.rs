//! The grid: agents × worlds × the product of the axes, then the extra cells; each cell an
//! agent file, a world file and the overrides of each, with the place in the sweep file it
//! came from. Cells are numbered in this order (the `cell` column of the results).

use crate::spec::SweepFile;
use lida_config::{ConfigError, Override};
use std::collections::BTreeMap;
use std::path::Path;

/// Which config an override path reaches.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    /// `agent:...`.
    Agent,
    /// `world:...`.
    World,
}

/// One override of a cell, with where the sweep file states it.
#[derive(Clone, Debug, PartialEq)]
pub struct CellOverride {
    /// The path as written, `agent:...` or `world:...`.
    pub written: String,
    /// Agent or world.
    pub target: Target,
    /// The path in that config and the value.
    pub set: Override,
    /// Byte offset in the sweep file of the entry that states it.
    pub offset: usize,
}

/// A cell of the grid.
#[derive(Clone, Debug, PartialEq)]
pub struct CellSpec {
    /// Its number, from 0.
    pub cell: u32,
    /// Its label (unique in the sweep).
    pub label: String,
    /// The agent file as written in the sweep file.
    pub agent: String,
    /// The world file as written.
    pub world: String,
    /// The overrides, in order.
    pub overrides: Vec<CellOverride>,
    /// Byte offset of the entry naming the cell's agent (or of its `[[cell]]`).
    pub offset: usize,
}

impl CellSpec {
    /// The overrides of `target`.
    pub fn overrides_of(&self, target: Target) -> Vec<Override> {
        self.overrides
            .iter()
            .filter(|o| o.target == target)
            .map(|o| o.set.clone())
            .collect()
    }

    /// The overrides as a JSON object, path as written → value.
    pub fn overrides_json(&self) -> String {
        let map: serde_json::Map<String, serde_json::Value> = self
            .overrides
            .iter()
            .map(|o| (o.written.clone(), toml_to_json(&o.set.value)))
            .collect();
        serde_json::Value::Object(map).to_string()
    }
}

/// A TOML value as JSON (dates as their TOML text).
fn toml_to_json(value: &toml::Value) -> serde_json::Value {
    serde_json::to_value(value).unwrap_or_else(|_| serde_json::Value::String(value.to_string()))
}

/// Splits `agent:a.b` / `world:a.b`; an error at `offset` otherwise.
fn split_path(
    file: &SweepFile,
    written: &str,
    value: &toml::Value,
    offset: usize,
) -> Result<CellOverride, ConfigError> {
    let (target, path) = if let Some(p) = written.strip_prefix("agent:") {
        (Target::Agent, p)
    } else if let Some(p) = written.strip_prefix("world:") {
        (Target::World, p)
    } else {
        return Err(file.error_at(
            offset,
            "path",
            format!("`{written}`: a path starts with `agent:` or `world:`"),
        ));
    };
    if path.is_empty() {
        return Err(file.error_at(
            offset,
            "path",
            format!("`{written}`: no path after the colon"),
        ));
    }
    Ok(CellOverride {
        written: written.to_owned(),
        target,
        set: Override::new(path, value.clone()),
        offset,
    })
}

/// The file stem of `written` (`agent_configs/dynamic.toml` → `dynamic`).
fn stem(written: &str) -> String {
    Path::new(written)
        .file_stem()
        .map_or_else(|| written.to_owned(), |s| s.to_string_lossy().into_owned())
}

/// Every cell of the sweep, numbered; errors name the sweep file's line.
pub fn cells(file: &SweepFile) -> Result<Vec<CellSpec>, ConfigError> {
    let spec = &file.spec;
    if spec.worlds.is_empty() {
        return Err(file.error_at(0, "worlds", "a sweep needs at least one world"));
    }
    let combos = axis_combinations(file)?;
    let many_worlds = spec.worlds.len() > 1;
    let mut out: Vec<CellSpec> = Vec::new();
    for agent in &spec.agents {
        for world in &spec.worlds {
            for combo in &combos {
                let mut label = stem(agent.get_ref());
                if many_worlds {
                    label = format!("{label}@{}", stem(world.get_ref()));
                }
                for o in combo {
                    label = format!("{label} {}={}", o.written, o.set.value);
                }
                push(
                    &mut out,
                    file,
                    label,
                    agent.get_ref(),
                    world.get_ref(),
                    combo.clone(),
                    agent.span().start,
                )?;
            }
        }
    }
    for extra in &spec.cells {
        let (offset, cell) = (extra.span().start, extra.get_ref());
        let overrides = cell
            .set
            .iter()
            .map(|(path, value)| split_path(file, path, value, offset))
            .collect::<Result<Vec<_>, _>>()?;
        let worlds: Vec<&str> = match &cell.world {
            Some(w) => vec![w.as_str()],
            None => spec.worlds.iter().map(|w| w.get_ref().as_str()).collect(),
        };
        for world in worlds {
            let label = if many_worlds && cell.world.is_none() {
                format!("{}@{}", cell.label, stem(world))
            } else {
                cell.label.clone()
            };
            push(
                &mut out,
                file,
                label,
                &cell.agent,
                world,
                overrides.clone(),
                offset,
            )?;
        }
    }
    if out.is_empty() {
        return Err(file.error_at(
            0,
            "agents",
            "the sweep has no cell: name agents or add a [[cell]]",
        ));
    }
    Ok(out)
}

/// Adds a cell, refusing a label already taken.
fn push(
    out: &mut Vec<CellSpec>,
    file: &SweepFile,
    label: String,
    agent: &str,
    world: &str,
    overrides: Vec<CellOverride>,
    offset: usize,
) -> Result<(), ConfigError> {
    if out.iter().any(|c| c.label == label) {
        return Err(file.error_at(offset, "label", format!("two cells are labelled `{label}`")));
    }
    let cell = u32::try_from(out.len())
        .map_err(|_| file.error_at(offset, "axis", "more than 2^32 cells"))?;
    out.push(CellSpec {
        cell,
        label,
        agent: agent.to_owned(),
        world: world.to_owned(),
        overrides,
        offset,
    });
    Ok(())
}

/// The product of the axes' values (the last axis varying fastest); one empty combination
/// without axes.
fn axis_combinations(file: &SweepFile) -> Result<Vec<Vec<CellOverride>>, ConfigError> {
    let mut combos: Vec<Vec<CellOverride>> = vec![Vec::new()];
    let mut seen: BTreeMap<&str, ()> = BTreeMap::new();
    for axis in &file.spec.axes {
        let (offset, a) = (axis.span().start, axis.get_ref());
        if a.values.is_empty() {
            return Err(file.error_at(
                offset,
                "values",
                format!("axis `{}` has no values", a.path),
            ));
        }
        if seen.insert(a.path.as_str(), ()).is_some() {
            return Err(file.error_at(offset, "path", format!("two axes vary `{}`", a.path)));
        }
        let overrides = a
            .values
            .iter()
            .map(|v| split_path(file, &a.path, v, offset))
            .collect::<Result<Vec<_>, _>>()?;
        combos = combos
            .into_iter()
            .flat_map(|combo| {
                overrides.iter().map(move |o| {
                    let mut next = combo.clone();
                    next.push(o.clone());
                    next
                })
            })
            .collect();
    }
    Ok(combos)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(text: &str) -> SweepFile {
        SweepFile::parse(Path::new("s.toml"), text.into()).unwrap()
    }

    const HEAD: &str = "name = \"t\"\nagents = [\"a/dyn.toml\", \"a/c.toml\"]\nworlds = [\"w.toml\"]\n\
                        seeds = [0]\ntrials = 1\nsteps = 1\n";

    #[test]
    fn the_grid_is_agents_times_the_axes_then_the_extra_cells() {
        let f = file(&format!(
            "{HEAD}[[axis]]\npath = \"agent:sms.initial_q\"\nvalues = [0.0, 1.0]\n\
             [[axis]]\npath = \"world:box.*.mass\"\nvalues = [0.1, 0.2, 0.3]\n\
             [[cell]]\nlabel = \"ctl\"\nagent = \"a/dyn.toml\"\nset = {{ \"agent:x\" = 1 }}\n"
        ));
        let cells = cells(&f).unwrap();
        assert_eq!(cells.len(), 2 * 2 * 3 + 1);
        assert_eq!(
            cells[0].label,
            "dyn agent:sms.initial_q=0.0 world:box.*.mass=0.1"
        );
        assert_eq!(
            cells[1].label,
            "dyn agent:sms.initial_q=0.0 world:box.*.mass=0.2"
        );
        assert_eq!(
            cells[6].label,
            "c agent:sms.initial_q=0.0 world:box.*.mass=0.1"
        );
        assert_eq!(cells[12].label, "ctl");
        assert_eq!(cells[12].cell, 12);
        assert_eq!(cells[1].overrides_of(Target::World)[0].path, "box.*.mass");
        assert_eq!(
            cells[1].overrides_json(),
            r#"{"agent:sms.initial_q":0.0,"world:box.*.mass":0.2}"#
        );
    }

    #[test]
    fn a_path_without_its_target_names_the_axis_line() {
        let f = file(&format!(
            "{HEAD}[[axis]]\npath = \"sms.initial_q\"\nvalues = [0.0]\n"
        ));
        let e = cells(&f).unwrap_err();
        assert_eq!(e.line, Some(7), "{e}");
        assert!(e.message.contains("starts with `agent:`"), "{e}");
    }
}
