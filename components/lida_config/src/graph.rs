//! Graph files: read, parse into [`GraphDecl`], resolve with [`Graph::resolve`] (which checks
//! kinds, ports, types, single sources and loops), then check the files an external component
//! names (its schemas). Errors name the file, the line and the field, like agents'.

use crate::error::ConfigError;
use crate::{Loaded, SourceFile, graph_compose, locate};
use lida_graph::{Graph, GraphDecl, PortType, Role};
use std::path::{Path, PathBuf};

/// The default graph's path, as users write it.
pub const DEFAULT_GRAPH: &str = "agent_configs/graphs/lida_cycle.toml";

/// The default graph's text, built into the binary.
const DEFAULT_GRAPH_TEXT: &str = include_str!("../../../agent_configs/graphs/lida_cycle.toml");

/// Loads, parses and checks a graph file.
pub fn load_graph(path: impl AsRef<Path>) -> Result<Loaded<Graph>, ConfigError> {
    let path = path.as_ref().to_path_buf();
    let source = crate::merge::read(&path)?;
    parse_graph(source)
}

/// The paper's graph (`agent_configs/graphs/lida_cycle.toml`), as built into the binary.
pub fn default_graph() -> Loaded<Graph> {
    let source = SourceFile {
        path: PathBuf::from(format!("{DEFAULT_GRAPH} (built in)")),
        text: DEFAULT_GRAPH_TEXT.to_owned(),
    };
    match parse_graph(source) {
        Ok(graph) => graph,
        // The shipped file is checked by a test; a failure here is a build of a broken tree.
        Err(e) => panic!("the built-in graph is invalid: {e}"),
    }
}

/// A shipped graph by its name (`lida_cycle`, `two_codelets`: [`graph_compose::SHIPPED`]),
/// loaded and checked; `None` for a name lida does not ship.
pub fn shipped_graph(name: &str) -> Option<Result<Loaded<Graph>, ConfigError>> {
    graph_compose::shipped(name).map(parse_graph)
}

/// Whether a graph as written in a sweep or on a command line is a shipped graph's name
/// rather than a path: no `/` and no `.toml`.
pub fn is_graph_name(written: &str) -> bool {
    !written.contains('/') && !written.ends_with(".toml")
}

/// `path`'s graph, or the built-in default.
pub fn graph_or_default(path: Option<&Path>) -> Result<Loaded<Graph>, ConfigError> {
    path.map_or_else(|| Ok(default_graph()), load_graph)
}

/// Parses and checks a graph from its text, merged over the graphs it `extends`
/// ([`crate::graph_compose`]).
pub fn parse_graph(source: SourceFile) -> Result<Loaded<Graph>, ConfigError> {
    // The graph's folder is its file's, `.` for a bare file name (whose parent is ""), made
    // absolute so that an external's working directory does not depend on who starts it.
    let dir = source
        .path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf);
    let dir = std::path::absolute(&dir).unwrap_or(dir);
    let composed = graph_compose::compose(source)?;
    let mut loaded = Loaded {
        config: Graph::default(),
        sources: composed.sources,
        origins: composed.origins,
    };
    let table = toml::Value::Table(composed.table);
    let decl: GraphDecl = serde_path_to_error::deserialize(table.clone()).map_err(|e| {
        let mut located = locate::locate_serde(&loaded.sources, &e);
        if let Some((field, message)) = explain_input(&table, &e) {
            (located.field, located.message) = (Some(field), message);
        }
        match &located.field {
            Some(field) if field.starts_with("component[") => {
                let invalid = lida_core::InvalidConfig::new(field, located.message.clone());
                let mut moved = loaded.locate(&invalid);
                moved.suggestion.clone_from(&located.suggestion);
                moved
            }
            _ => located,
        }
    })?;
    loaded.config = Graph::resolve(&decl, &dir).map_err(|e| loaded.locate(&e))?;
    check_schemas(&loaded)?;
    for warning in unread_outputs(&loaded) {
        tracing::warn!("{warning}");
    }
    Ok(loaded)
}

/// The outputs nobody reads, each as a warning located at its component: every output of an
/// external that no input is wired to, and every built-in component (but the environment)
/// none of whose outputs is read. Such a component runs and changes nothing: most often an
/// input forgotten, e.g. a new codelet not added to the Global Workspace's `coalition` list.
pub fn unread_outputs(loaded: &Loaded<Graph>) -> Vec<ConfigError> {
    let graph = &loaded.config;
    let read = |instance: &str, port: &str| {
        graph.instances.iter().any(|i| {
            i.inputs
                .iter()
                .any(|input| input.from.component == instance && input.from.port == port)
        })
    };
    let mut warnings = Vec::new();
    for (k, instance) in graph.instances.iter().enumerate() {
        let unread: Vec<&str> = instance
            .outputs
            .iter()
            .map(|o| o.port.as_str())
            .filter(|port| !read(&instance.name, port))
            .collect();
        let (path, ports) = match &instance.role {
            Role::External(_) => match unread.first() {
                Some(port) => (format!("component[{k}].outputs.{port}"), unread.clone()),
                None => continue,
            },
            Role::Builtin(kind) if !kind.owns_time() && unread.len() == instance.outputs.len() => {
                (format!("component[{k}]"), unread.clone())
            }
            Role::Builtin(_) => continue,
        };
        if ports.is_empty() {
            continue;
        }
        let message = format!(
            "nobody reads {} of `{}` ({}): it runs but changes nothing (wire it to an input, \
             e.g. add it to the Global Workspace's `coalition` list)",
            if ports.len() == 1 {
                "the output"
            } else {
                "the outputs"
            },
            instance.name,
            ports.join(", ")
        );
        warnings.push(loaded.locate(&lida_core::InvalidConfig::new(path, message)));
    }
    warnings
}

/// The forms an input may take, in words.
const FORMS: &str = concat!(
    "an input is \"<component>/<port>\", a list of them (an input that takes many), ",
    "or an external's { from = \"<component>/<port>\", type = \"<Type>\", schema = \"<file>.json\" }",
);

/// What an input that is none of the forms is missing, in words rather than serde's ("did not
/// match any variant of untagged enum InputDecl"): the field to name and the message.
fn explain_input(
    table: &toml::Value,
    error: &serde_path_to_error::Error<toml::de::Error>,
) -> Option<(String, String)> {
    if !error.inner().message().contains("untagged enum InputDecl") {
        return None;
    }
    let field = error.path().to_string();
    let value = value_at(table, &field)?;
    let Some(declared) = value.as_table() else {
        return Some((field, format!("{FORMS}; got {}", value.type_str())));
    };
    let unknown: Vec<&str> = declared
        .keys()
        .map(String::as_str)
        .filter(|k| !["from", "type", "schema"].contains(k))
        .collect();
    if let Some(key) = unknown.first() {
        return Some((
            format!("{field}.{key}"),
            format!("unknown key `{key}`: {FORMS}"),
        ));
    }
    let missing: Vec<&str> = ["from", "type", "schema"]
        .into_iter()
        .filter(|k| !declared.contains_key(*k))
        .collect();
    let first = missing.first().copied().unwrap_or("from");
    let hint = if first == "schema" {
        " (`lida graph --schemas DIR` writes every built-in type's schema file)"
    } else {
        ""
    };
    let what = missing
        .iter()
        .map(|k| format!("`{k}`"))
        .collect::<Vec<_>>()
        .join(" and ");
    Some((
        format!("{field}.{first}"),
        format!("{what} missing: an external's input is {{ from, type, schema }}{hint}"),
    ))
}

/// The value at a serde path (`component[0].inputs.situation`) of `table`.
fn value_at<'a>(table: &'a toml::Value, path: &str) -> Option<&'a toml::Value> {
    let mut value = table;
    for key in path.split('.') {
        let (name, index) = match key.split_once('[') {
            Some((name, rest)) => (name, rest.trim_end_matches(']').parse::<usize>().ok()),
            None => (key, None),
        };
        value = value.get(name)?;
        if let Some(i) = index {
            value = value.get(i)?;
        }
    }
    Some(value)
}

/// Every schema file an external component names exists and is JSON.
fn check_schemas(loaded: &Loaded<Graph>) -> Result<(), ConfigError> {
    for (i, instance) in loaded.config.instances.iter().enumerate() {
        let Role::External(external) = &instance.role else {
            continue;
        };
        let ports = instance
            .inputs
            .iter()
            .map(|p| ("inputs", &p.port, &p.schema))
            .chain(
                instance
                    .outputs
                    .iter()
                    .map(|p| ("outputs", &p.port, &p.schema)),
            );
        for (side, port, schema) in ports {
            let Some(schema) = schema else { continue };
            let file = external.dir.join(schema);
            let problem = match std::fs::read_to_string(&file) {
                Err(e) => Some(format!("schema {}: cannot read: {e}", file.display())),
                Ok(text) => serde_json::from_str::<serde_json::Value>(&text)
                    .err()
                    .map(|e| format!("schema {}: not JSON: {e}", file.display())),
            };
            if let Some(message) = problem {
                let invalid = lida_core::InvalidConfig::new(
                    format!("component[{i}].{side}.{port}.schema"),
                    message,
                );
                return Err(loaded.locate(&invalid));
            }
        }
    }
    Ok(())
}

/// The JSON Schema text of an external's port, read from its file (the graph checked it).
pub fn external_schema(graph: &Graph, component: &str, port: &str) -> Option<(String, String)> {
    let instance = graph.instance(component)?;
    let Role::External(external) = &instance.role else {
        return None;
    };
    let output = instance.output(port)?;
    let file = external.dir.join(output.schema.as_ref()?);
    let text = std::fs::read_to_string(file).ok()?;
    let name = match &output.message {
        PortType::Builtin(t) => format!("lida.{}", t.name()),
        PortType::Custom(name) => format!("{component}.{name}"),
    };
    Some((name, text))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_built_in_graph_is_the_shipped_file_and_valid() {
        let shipped = load_graph(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../agent_configs/graphs/lida_cycle.toml"
        ))
        .unwrap();
        assert_eq!(shipped.config, default_graph().config);
        assert_eq!(shipped.config.instances.len(), 9);
    }

    fn graph_in(dir: &Path, text: &str) -> Result<Loaded<Graph>, ConfigError> {
        let file = dir.join("g.toml");
        std::fs::write(&file, text).unwrap();
        load_graph(file)
    }

    #[test]
    fn no_shipped_graph_has_an_output_nobody_reads_and_a_forgotten_codelet_is_named() {
        let graphs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../agent_configs/graphs");
        for entry in std::fs::read_dir(graphs).unwrap() {
            let path = entry.unwrap().path();
            let graph = load_graph(&path).unwrap();
            assert!(unread_outputs(&graph).is_empty(), "{}", path.display());
        }
        for name in ["lida_cycle", "two_codelets"] {
            assert!(shipped_graph(name).unwrap().is_ok(), "{name}");
        }
        assert!(shipped_graph("three_codelets").is_none());
        let dir = tempfile::tempdir().unwrap();
        let text = "extends = \"lida_cycle\"\n[[component]]\nname = \"second\"\n\
                    kind = \"attention\"\ninputs = { situation = \"csm/situation\" }\n";
        let warnings = unread_outputs(&graph_in(dir.path(), text).unwrap());
        assert_eq!(warnings.len(), 1, "{warnings:?}");
        let w = &warnings[0];
        assert_eq!(
            (w.line, w.field.as_deref()),
            (Some(2), Some("component[0]"))
        );
        assert!(w.file.ends_with("g.toml"), "{w}");
        assert!(
            w.message
                .starts_with("nobody reads the output of `second` (coalition)"),
            "{w}"
        );
    }

    #[test]
    fn an_input_that_is_none_of_the_forms_says_what_it_lacks() {
        let dir = tempfile::tempdir().unwrap();
        let external = |situation: &str| {
            format!(
                "extends = \"lida_cycle\"\n[[component]]\nname = \"x\"\nkind = \"external\"\n\
                 command = [\"python3\", \"x.py\"]\ninputs.situation = {situation}\n"
            )
        };
        let e = graph_in(
            dir.path(),
            &external("{ from = \"csm/situation\", type = \"Situation\" }"),
        )
        .unwrap_err();
        assert_eq!(
            (e.line, e.field.as_deref()),
            (Some(6), Some("component[0].inputs.situation.schema")),
            "{e}"
        );
        assert!(e.message.starts_with("`schema` missing"), "{e}");
        let e = graph_in(dir.path(), &external("{ from = \"csm/situation\" }")).unwrap_err();
        assert!(e.message.starts_with("`type` and `schema` missing"), "{e}");
        let e = graph_in(
            dir.path(),
            &external("{ from = \"csm/situation\", typ = \"Situation\" }"),
        )
        .unwrap_err();
        assert_eq!(
            e.field.as_deref(),
            Some("component[0].inputs.situation.typ"),
            "{e}"
        );
        let e = graph_in(dir.path(), &external("3")).unwrap_err();
        assert!(e.message.contains("got integer"), "{e}");
    }
}
