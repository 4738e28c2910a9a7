//! A resolved graph written back as a graph file of its own: no `extends`, every component
//! with its kind, its inputs as wired and its params. Recordings keep it in their metadata, so
//! that `lida replay --verify` rebuilds the graph that ran.

use crate::graph::{Graph, Instance, Params, Role};
use std::fmt::Write;

impl Graph {
    /// The graph as a self-contained graph file (TOML) that resolves to the same graph.
    pub fn to_toml(&self) -> String {
        let mut out = String::new();
        if let Some(d) = &self.description {
            let _ = writeln!(out, "description = {}", string(d));
        }
        for instance in &self.instances {
            component(&mut out, instance);
        }
        out
    }
}

fn component(out: &mut String, instance: &Instance) {
    let _ = writeln!(out, "\n[[component]]\nname = {}", string(&instance.name));
    match &instance.role {
        Role::Builtin(kind) => {
            let _ = writeln!(out, "kind = {}", string(kind.name()));
            let mut ports: Vec<&str> = Vec::new();
            for input in &instance.inputs {
                if !ports.contains(&input.port.as_str()) {
                    ports.push(&input.port);
                }
            }
            for port in ports {
                let sources: Vec<String> = instance
                    .inputs
                    .iter()
                    .filter(|i| i.port == port)
                    .map(|i| string(&i.from.to_string()))
                    .collect();
                let fan_in = kind
                    .port(crate::Direction::Input, port)
                    .is_some_and(|p| p.fan_in);
                let value = if fan_in && sources.len() > 1 {
                    format!("[{}]", sources.join(", "))
                } else {
                    sources.join("")
                };
                let _ = writeln!(out, "inputs.{port} = {value}");
            }
        }
        Role::External(external) => {
            let _ = writeln!(out, "kind = \"external\"");
            let command: Vec<String> = external.command.iter().map(|c| string(c)).collect();
            let _ = writeln!(out, "command = [{}]", command.join(", "));
            for input in &instance.inputs {
                let schema = input.schema.as_ref().map(|s| s.display().to_string());
                let _ = writeln!(
                    out,
                    "inputs.{} = {{ from = {}, type = {}, schema = {} }}",
                    input.port,
                    string(&input.from.to_string()),
                    string(input.message.name()),
                    string(&schema.unwrap_or_default())
                );
            }
            for output in &instance.outputs {
                let schema = output.schema.as_ref().map(|s| s.display().to_string());
                let _ = writeln!(
                    out,
                    "outputs.{} = {{ type = {}, schema = {} }}",
                    output.port,
                    string(output.message.name()),
                    string(&schema.unwrap_or_default())
                );
            }
        }
    }
    match &instance.params {
        Params::Kind => {}
        Params::Section(name) => {
            let _ = writeln!(out, "params = {}", string(name));
        }
        Params::Inline(fields) => {
            let value = serde_json::Value::Object(fields.clone());
            let _ = writeln!(out, "params = {}", value_toml(&value));
        }
    }
}

/// A TOML basic string (JSON's escapes are TOML's).
fn string(s: &str) -> String {
    serde_json::Value::String(s.to_owned()).to_string()
}

/// A JSON value as a TOML inline value.
fn value_toml(value: &serde_json::Value) -> String {
    use serde_json::Value as V;
    match value {
        V::Null => "\"\"".to_owned(),
        V::Bool(b) => b.to_string(),
        V::Number(n) => match n.as_f64() {
            Some(f) if n.is_f64() && f.fract() == 0.0 && f.is_finite() => format!("{f:.1}"),
            _ => n.to_string(),
        },
        V::String(s) => string(s),
        V::Array(items) => {
            let items: Vec<String> = items.iter().map(value_toml).collect();
            format!("[{}]", items.join(", "))
        }
        V::Object(fields) => {
            let fields: Vec<String> = fields
                .iter()
                .map(|(k, v)| format!("{} = {}", string(k), value_toml(v)))
                .collect();
            format!("{{ {} }}", fields.join(", "))
        }
    }
}
