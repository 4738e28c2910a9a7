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
    let decl: GraphDecl = serde_path_to_error::deserialize(toml::Value::Table(composed.table))
        .map_err(|e| {
            let located = locate::locate_serde(&loaded.sources, &e);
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
    Ok(loaded)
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
}
