//! The grid: agents × worlds × the product of the axes, then the extra cells; each cell an
//! agent file, a world file and the overrides of each, with the place in the sweep file it
//! came from. Cells are numbered in this order (the `cell` column of the results).

use crate::spec::{GRAPH_AXIS, SweepFile};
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
    /// The graph as written (a path relative to the sweep file or a shipped graph's name);
    /// none: the paper's.
    pub graph: Option<String>,
    /// Byte offset of the entry naming the graph.
    pub graph_offset: usize,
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

    /// The overrides as a JSON object, path as written → value, and the graph (if the cell
    /// names one) as `"graph"`.
    pub fn overrides_json(&self) -> String {
        let mut map: serde_json::Map<String, serde_json::Value> = self
            .overrides
            .iter()
            .map(|o| (o.written.clone(), toml_to_json(&o.set.value)))
            .collect();
        if let Some(graph) = &self.graph {
            map.insert(GRAPH_AXIS.to_owned(), graph.clone().into());
        }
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

/// One combination of the axes' values: the overrides, the graph of a graph axis, and the
/// label's words, in the axes' order.
#[derive(Clone, Debug, Default)]
struct Combo {
    overrides: Vec<CellOverride>,
    graph: Option<(String, usize)>,
    words: Vec<String>,
}

/// What a cell is made of, before it is numbered.
struct Parts<'a> {
    label: String,
    agent: &'a str,
    world: &'a str,
    overrides: Vec<CellOverride>,
    offset: usize,
    graph: Option<(String, usize)>,
}

/// Every cell of the sweep, numbered; errors name the sweep file's line.
pub fn cells(file: &SweepFile) -> Result<Vec<CellSpec>, ConfigError> {
    let spec = &file.spec;
    if spec.worlds.is_empty() {
        return Err(file.error_at(0, "worlds", "a sweep needs at least one world"));
    }
    let combos = axis_combinations(file)?;
    let many_worlds = spec.worlds.len() > 1;
    let sweep_graph = spec
        .graph
        .as_ref()
        .map(|g| (g.get_ref().clone(), g.span().start));
    let mut out: Vec<CellSpec> = Vec::new();
    for agent in &spec.agents {
        for world in &spec.worlds {
            for combo in &combos {
                let mut label = stem(agent.get_ref());
                if many_worlds {
                    label = format!("{label}@{}", stem(world.get_ref()));
                }
                for word in &combo.words {
                    label = format!("{label} {word}");
                }
                let parts = Parts {
                    label,
                    agent: agent.get_ref(),
                    world: world.get_ref(),
                    overrides: combo.overrides.clone(),
                    offset: agent.span().start,
                    graph: combo.graph.clone().or_else(|| sweep_graph.clone()),
                };
                push(&mut out, file, parts)?;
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
        let graph = match &cell.graph {
            Some(g) => Some((g.clone(), offset)),
            None => sweep_graph.clone(),
        };
        for world in worlds {
            let label = if many_worlds && cell.world.is_none() {
                format!("{}@{}", cell.label, stem(world))
            } else {
                cell.label.clone()
            };
            let parts = Parts {
                label,
                agent: &cell.agent,
                world,
                overrides: overrides.clone(),
                offset,
                graph: graph.clone(),
            };
            push(&mut out, file, parts)?;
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
fn push(out: &mut Vec<CellSpec>, file: &SweepFile, parts: Parts<'_>) -> Result<(), ConfigError> {
    let Parts {
        label,
        agent,
        world,
        overrides,
        offset,
        graph,
    } = parts;
    if out.iter().any(|c| c.label == label) {
        return Err(file.error_at(offset, "label", format!("two cells are labelled `{label}`")));
    }
    let cell = u32::try_from(out.len())
        .map_err(|_| file.error_at(offset, "axis", "more than 2^32 cells"))?;
    let (graph, graph_offset) = graph.map_or((None, offset), |(g, at)| (Some(g), at));
    out.push(CellSpec {
        cell,
        label,
        agent: agent.to_owned(),
        world: world.to_owned(),
        overrides,
        offset,
        graph,
        graph_offset,
    });
    Ok(())
}

/// The choices of one axis, each as a combination of one.
fn axis_choices(
    file: &SweepFile,
    axis: &crate::spec::Axis,
    offset: usize,
) -> Result<Vec<Combo>, ConfigError> {
    if axis.path != GRAPH_AXIS {
        return axis
            .values
            .iter()
            .map(|v| {
                let o = split_path(file, &axis.path, v, offset)?;
                let words = vec![format!("{}={}", o.written, o.set.value)];
                Ok(Combo {
                    overrides: vec![o],
                    graph: None,
                    words,
                })
            })
            .collect();
    }
    axis.values
        .iter()
        .map(|v| match v.as_str() {
            Some(graph) => Ok(Combo {
                overrides: Vec::new(),
                graph: Some((graph.to_owned(), offset)),
                words: vec![format!("graph={}", stem(graph))],
            }),
            None => Err(file.error_at(
                offset,
                "values",
                format!(
                    "a graph axis takes graph files or shipped graphs' names (strings), got {v}"
                ),
            )),
        })
        .collect()
}

/// The product of the axes' values (the last axis varying fastest); one empty combination
/// without axes.
fn axis_combinations(file: &SweepFile) -> Result<Vec<Combo>, ConfigError> {
    let mut combos: Vec<Combo> = vec![Combo::default()];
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
        let choices = axis_choices(file, a, offset)?;
        combos = combos
            .into_iter()
            .flat_map(|combo| {
                choices.iter().map(move |choice| {
                    let mut next = combo.clone();
                    next.overrides.extend(choice.overrides.iter().cloned());
                    next.words.extend(choice.words.iter().cloned());
                    if choice.graph.is_some() {
                        next.graph.clone_from(&choice.graph);
                    }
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
    fn a_graph_axis_and_a_cell_graph_name_each_cell_s_graph() {
        let f = file(&format!(
            "{HEAD}graph = \"mine.toml\"\n[[axis]]\npath = \"graph\"\n\
             values = [\"lida_cycle\", \"g/two.toml\"]\n\
             [[cell]]\nlabel = \"ctl\"\nagent = \"a/dyn.toml\"\ngraph = \"two_codelets\"\n\
             [[cell]]\nlabel = \"plain\"\nagent = \"a/dyn.toml\"\n"
        ));
        let cells = cells(&f).unwrap();
        let got: Vec<(&str, Option<&str>)> = cells
            .iter()
            .map(|c| (c.label.as_str(), c.graph.as_deref()))
            .collect();
        assert_eq!(
            got,
            [
                ("dyn graph=lida_cycle", Some("lida_cycle")),
                ("dyn graph=two", Some("g/two.toml")),
                ("c graph=lida_cycle", Some("lida_cycle")),
                ("c graph=two", Some("g/two.toml")),
                ("ctl", Some("two_codelets")),
                ("plain", Some("mine.toml")),
            ]
        );
        assert_eq!(cells[1].overrides_json(), r#"{"graph":"g/two.toml"}"#);
        assert_eq!(f.line_column(cells[1].graph_offset).0, 8);
        let bad = file(&format!("{HEAD}[[axis]]\npath = \"graph\"\nvalues = [1]\n"));
        let e = super::cells(&bad).unwrap_err();
        assert!(e.message.contains("a graph axis takes graph files"), "{e}");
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
