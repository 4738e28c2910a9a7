//! A declared graph as text and as Graphviz DOT (`lida graph --graph G.toml`, no run needed).

use crate::graph::{Graph, Role};
use std::fmt::Write;

impl Graph {
    /// Every component with its kind, inputs (and where they come from) and outputs, with
    /// their message types.
    pub fn describe(&self) -> String {
        let mut out = String::new();
        if let Some(d) = &self.description {
            let _ = writeln!(out, "{d}");
        }
        for instance in &self.instances {
            let kind = match &instance.role {
                Role::Builtin(kind) => kind.name().to_owned(),
                Role::External(e) => format!("external: {}", e.command.join(" ")),
            };
            let _ = writeln!(out, "{} ({kind})", instance.name);
            for input in &instance.inputs {
                let _ = writeln!(
                    out,
                    "  ← {:<12} from {} [{}]",
                    input.port,
                    input.from,
                    input.message.name()
                );
            }
            for output in &instance.outputs {
                let _ = writeln!(out, "  → {:<12} [{}]", output.port, output.message.name());
            }
        }
        out
    }

    /// The graph in Graphviz DOT: a node per component (externals dashed), an edge per
    /// input, labelled with its port.
    pub fn dot(&self) -> String {
        let mut dot = String::from("digraph lida {\n  rankdir=LR;\n");
        for instance in &self.instances {
            let style = match instance.role {
                Role::Builtin(_) => "",
                Role::External(_) => ", style=dashed",
            };
            let _ = writeln!(dot, "  \"{0}\" [label=\"{0}\"{style}];", instance.name);
        }
        for instance in &self.instances {
            for input in &instance.inputs {
                let _ = writeln!(
                    dot,
                    "  \"{}\" -> \"{}\" [label=\"{}\"];",
                    input.from.component, instance.name, input.from.port
                );
            }
        }
        dot.push_str("}\n");
        dot
    }
}
