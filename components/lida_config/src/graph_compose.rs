//! Graphs that compose: a graph file may say `extends = "lida_cycle"` (a shipped graph, by
//! name, from any folder) or `extends = "base.toml"` (a path, relative to itself), then
//! - add components: a `[[component]]` whose name the base does not have is appended;
//! - change one: a `[[component]]` with a base component's name sets what it gives over the
//!   base's (each of its `inputs` rewires that input, `params` replaces the params; its kind,
//!   if given, must be the same);
//! - remove some: `remove = ["name", ...]` (a component still wired after that is an error).
//!
//! Every error names the file that wrote the field, its line and the field as that file
//! writes it (`component[j]` counts that file's components).

use crate::error::ConfigError;
use crate::locate;
use crate::{SourceFile, merge};
use lida_core::InvalidConfig;
use std::path::{Path, PathBuf};
use toml::{Table, Value};

/// The graphs shipped with lida, by the name `extends` may give.
pub const SHIPPED: &[(&str, &str)] = &[
    (
        "lida_cycle",
        include_str!("../../../agent_configs/graphs/lida_cycle.toml"),
    ),
    (
        "two_codelets",
        include_str!("../../../agent_configs/graphs/two_codelets.toml"),
    ),
];

/// Which file wrote a merged component, and as which of its components: most derived first.
pub type Origins = Vec<Vec<(usize, usize)>>;

/// A graph file merged over its bases: the merged table (no `extends`, no `remove`), the files
/// (most derived first) and each merged component's origins.
#[derive(Debug)]
pub(crate) struct Composed {
    pub table: Table,
    pub sources: Vec<SourceFile>,
    pub origins: Origins,
}

/// The shipped graph called `name`, as a source.
pub(crate) fn shipped(name: &str) -> Option<SourceFile> {
    SHIPPED
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(n, text)| SourceFile {
            path: PathBuf::from(format!("agent_configs/graphs/{n}.toml (built in)")),
            text: (*text).to_owned(),
        })
}

/// Reads `source` and everything it extends, merged.
pub(crate) fn compose(source: SourceFile) -> Result<Composed, ConfigError> {
    let root = source.clone();
    compose_from(source, &mut Vec::new(), &root)
}

/// A file's identity for loop detection: its canonical path (a shipped graph: its name).
fn identity(path: &Path) -> PathBuf {
    std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf())
}

fn compose_from(
    source: SourceFile,
    seen: &mut Vec<PathBuf>,
    root: &SourceFile,
) -> Result<Composed, ConfigError> {
    let mut table = merge::parse(&source)?;
    let here = |message: String, field: &str| {
        locate::locate_path(std::slice::from_ref(&source), field, message)
    };
    seen.push(identity(&source.path));
    let base = match table.remove("extends") {
        None => None,
        Some(Value::String(name)) => {
            let base =
                base_source(&source.path, &name).map_err(|message| here(message, "extends"))?;
            if seen.contains(&identity(&base.path)) {
                // Said at the file the user named, where the chain starts.
                let message = format!(
                    "an extends loop: {} comes back to {}",
                    source.path.display(),
                    base.path.display()
                );
                return Err(locate::locate_path(
                    std::slice::from_ref(root),
                    "extends",
                    message,
                ));
            }
            Some(compose_from(base, seen, root)?)
        }
        Some(_) => {
            return Err(here(
                "`extends` is a graph's name or path".into(),
                "extends",
            ));
        }
    };
    let Some(mut base) = base else {
        let count = components(&table).len();
        let origins = (0..count).map(|j| vec![(0, j)]).collect();
        return Ok(Composed {
            table,
            sources: vec![source],
            origins,
        });
    };
    // The base's sources move one down: this file is source 0.
    for origin in base.origins.iter_mut().flatten() {
        origin.0 += 1;
    }
    let remove = table.remove("remove");
    let removed = apply_removals(&mut base, remove, &source)?;
    apply_components(&mut base, &mut table, &source)?;
    check_unwired(&base, &removed, &source)?;
    for (key, value) in table {
        base.table.insert(key, value);
    }
    base.sources.insert(0, source);
    Ok(base)
}

/// The file `name` names from the graph file at `from`: a shipped graph, or a path relative to
/// `from`'s folder.
fn base_source(from: &Path, name: &str) -> Result<SourceFile, String> {
    let is_path = name.contains('/') || name.ends_with(".toml");
    if !is_path {
        return shipped(name).ok_or_else(|| {
            let known: Vec<&str> = SHIPPED.iter().map(|(n, _)| *n).collect();
            format!(
                "no shipped graph `{name}` (shipped: {}; a path ends in .toml)",
                known.join(", ")
            )
        });
    }
    let path = from.parent().unwrap_or(Path::new(".")).join(name);
    let text = std::fs::read_to_string(&path)
        .map_err(|e| format!("extends {}: cannot read: {e}", path.display()))?;
    Ok(SourceFile { path, text })
}

fn components(table: &Table) -> Vec<Table> {
    match table.get("component") {
        Some(Value::Array(list)) => list.iter().filter_map(|v| v.as_table().cloned()).collect(),
        _ => Vec::new(),
    }
}

fn name_of(component: &Table) -> Option<&str> {
    component.get("name").and_then(Value::as_str)
}

/// `remove = [...]` of `source` over `base`; returns the names removed.
fn apply_removals(
    base: &mut Composed,
    remove: Option<Value>,
    source: &SourceFile,
) -> Result<Vec<String>, ConfigError> {
    let here = |message: String, field: String| {
        locate::locate_path(std::slice::from_ref(source), &field, message)
    };
    let names = match remove {
        None => return Ok(Vec::new()),
        Some(Value::Array(names)) => names,
        Some(_) => {
            return Err(here(
                "`remove` lists component names".into(),
                "remove".into(),
            ));
        }
    };
    let mut list = components(&base.table);
    let mut removed = Vec::with_capacity(names.len());
    for (k, name) in names.iter().enumerate() {
        let field = format!("remove[{k}]");
        let Some(name) = name.as_str() else {
            return Err(here("a component's name".into(), field));
        };
        let Some(at) = list.iter().position(|c| name_of(c) == Some(name)) else {
            let known: Vec<&str> = list.iter().filter_map(name_of).collect();
            let invalid = InvalidConfig::unknown(&field, "component of the base", name, known);
            return Err(locate::locate_invalid(
                std::slice::from_ref(source),
                &invalid,
            ));
        };
        list.remove(at);
        base.origins.remove(at);
        removed.push(name.to_owned());
    }
    base.table.insert(
        "component".into(),
        Value::Array(list.into_iter().map(Value::Table).collect()),
    );
    Ok(removed)
}

/// No component still reads a component `source` removed (`remove[k]` names it).
fn check_unwired(
    base: &Composed,
    removed: &[String],
    source: &SourceFile,
) -> Result<(), ConfigError> {
    for (k, name) in removed.iter().enumerate() {
        let prefix = format!("{name}/");
        let reads = |v: &Value| match v {
            Value::String(s) => s.starts_with(&prefix),
            Value::Array(list) => list
                .iter()
                .any(|s| s.as_str().is_some_and(|s| s.starts_with(&prefix))),
            Value::Table(t) => t
                .get("from")
                .and_then(Value::as_str)
                .is_some_and(|s| s.starts_with(&prefix)),
            _ => false,
        };
        for component in components(&base.table) {
            let Some(Value::Table(inputs)) = component.get("inputs") else {
                continue;
            };
            if let Some((port, _)) = inputs.iter().find(|(_, v)| reads(v)) {
                let message = format!(
                    "`{name}` is removed, but `{}`'s input `{port}` still reads it: rewire that input too",
                    name_of(&component).unwrap_or("?")
                );
                let field = format!("remove[{k}]");
                return Err(locate::locate_path(
                    std::slice::from_ref(source),
                    &field,
                    message,
                ));
            }
        }
    }
    Ok(())
}

/// The `[[component]]`s of `table` (from `source`) over `base`: added or changed.
fn apply_components(
    base: &mut Composed,
    table: &mut Table,
    source: &SourceFile,
) -> Result<(), ConfigError> {
    let own = components(table);
    table.remove("component");
    for (j, component) in own.iter().enumerate() {
        let name = name_of(component);
        if name.is_some() && own[..j].iter().any(|c| name_of(c) == name) {
            let message = format!("`{}` is declared twice in this file", name.unwrap_or("?"));
            let field = format!("component[{j}].name");
            return Err(locate::locate_path(
                std::slice::from_ref(source),
                &field,
                message,
            ));
        }
    }
    let mut list = components(&base.table);
    for (j, component) in own.into_iter().enumerate() {
        let Some(at) =
            name_of(&component).and_then(|n| list.iter().position(|c| name_of(c) == Some(n)))
        else {
            list.push(component);
            base.origins.push(vec![(0, j)]);
            continue;
        };
        let target = &mut list[at];
        let name = name_of(target).unwrap_or("?").to_owned();
        for (key, value) in component {
            match (key.as_str(), target.get_mut(&key), value) {
                ("kind", Some(kind), value) if *kind != value => {
                    let message = format!(
                        "`{name}` is a `{}` in its base: remove it and add a component of another name to change its kind",
                        kind.as_str().unwrap_or("?")
                    );
                    let field = format!("component[{j}].kind");
                    return Err(locate::locate_path(
                        std::slice::from_ref(source),
                        &field,
                        message,
                    ));
                }
                ("inputs" | "outputs", Some(Value::Table(mine)), Value::Table(over)) => {
                    mine.extend(over);
                }
                (_, _, value) => {
                    target.insert(key, value);
                }
            }
        }
        base.origins[at].insert(0, (0, j));
    }
    base.table.insert(
        "component".into(),
        Value::Array(list.into_iter().map(Value::Table).collect()),
    );
    Ok(())
}

/// Locates `invalid` (a path into the merged graph) in the file that wrote it: a field of
/// merged `component[i]` in the most derived file of its origins that has it, under that
/// file's own index.
pub(crate) fn locate(
    sources: &[SourceFile],
    origins: &Origins,
    invalid: &InvalidConfig,
) -> ConfigError {
    let Some((i, rest)) = component_path(&invalid.path) else {
        return locate::locate_invalid(sources, invalid);
    };
    let Some(origin) = origins.get(i) else {
        return locate::locate_invalid(sources, invalid);
    };
    let translated = |(src, j): (usize, usize)| {
        let mut moved = invalid.clone();
        moved.path = format!("component[{j}]{rest}");
        (src, moved)
    };
    let best = origin
        .iter()
        .map(|&o| translated(o))
        .find(|(src, moved)| {
            sources
                .get(*src)
                .is_some_and(|s| locate::has_path(&s.text, &moved.path))
        })
        .or_else(|| origin.last().map(|&o| translated(o)));
    match best {
        Some((src, moved)) if src < sources.len() => {
            locate::locate_invalid(std::slice::from_ref(&sources[src]), &moved)
        }
        _ => locate::locate_invalid(sources, invalid),
    }
}

/// `component[i]` and the rest of `path`, if it is a path into a component.
fn component_path(path: &str) -> Option<(usize, &str)> {
    let rest = path.strip_prefix("component[")?;
    let close = rest.find(']')?;
    Some((rest[..close].parse().ok()?, &rest[close + 1..]))
}
