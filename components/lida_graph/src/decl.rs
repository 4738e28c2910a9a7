//! A graph file as written: `[[component]]` tables, each with a name, a kind and its inputs
//! wired as `"<component>/<port>"`. An external component also gives the command that starts
//! it and a type and JSON Schema file for each of its ports:
//!
//! ```toml
//! [[component]]
//! name = "attention"
//! kind = "external"
//! command = ["python3", "../../tools/components/attention.py"]
//! inputs.situation = { from = "csm/situation", type = "Situation", schema = "situation.json" }
//! outputs.coalition = { type = "Coalition", schema = "coalition.json" }
//! ```
//!
//! [`crate::Graph::resolve`] checks it and resolves every name.

use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// The kind of a component that is not built in: any process that speaks the bus.
pub const EXTERNAL: &str = "external";

/// A graph file.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GraphDecl {
    /// What the graph is, in a sentence (shown by `lida graph`).
    #[serde(default)]
    pub description: Option<String>,
    /// The components (`[[component]]`), in the order `lida graph` lists them.
    #[serde(rename = "component", default)]
    pub components: Vec<ComponentDecl>,
}

/// One component of a graph file.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ComponentDecl {
    /// Its instance name: the `<component>` of its keys `lida/<run>/<component>/<port>`.
    pub name: String,
    /// A built-in kind (`environment`, `sensory_memory`, ..., `sms`) or `external`.
    pub kind: String,
    /// Its inputs, by port name: a built-in's as `"<component>/<port>"`, an external's as
    /// `{ from = "<component>/<port>", type = "...", schema = "file.json" }`.
    #[serde(default)]
    pub inputs: BTreeMap<String, InputDecl>,
    /// An external's outputs, by port name: `{ type = "...", schema = "file.json" }` (built-in
    /// kinds have theirs in the port table).
    #[serde(default)]
    pub outputs: BTreeMap<String, PortDecl>,
    /// An external's command line, run in the graph file's folder.
    #[serde(default)]
    pub command: Vec<String>,
    /// A built-in instance's parameters: inline (`params = { ... }`, the fields of its kind's
    /// section) or the name of a section of the agent file (`params = "stuck_attention"`).
    /// Without them it takes the agent's section of its kind.
    #[serde(default)]
    pub params: Option<ParamsDecl>,
}

/// Where an instance's parameters come from.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum ParamsDecl {
    /// A section of the agent file, by name.
    Section(String),
    /// The parameters themselves.
    Inline(serde_json::Map<String, serde_json::Value>),
}

/// Where an input comes from.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum InputDecl {
    /// A built-in's input: `"<component>/<port>"`.
    Wire(String),
    /// A built-in's input that takes many sources: `["<component>/<port>", ...]`.
    Many(Vec<String>),
    /// An external's input, with its type and schema.
    Declared(DeclaredInput),
}

/// An external component's input.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeclaredInput {
    /// The output it reads: `"<component>/<port>"`.
    pub from: String,
    /// The message type it expects (must be the type of `from`).
    #[serde(rename = "type")]
    pub message: String,
    /// Its JSON Schema file, relative to the graph file.
    pub schema: PathBuf,
}

/// An external component's output.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PortDecl {
    /// The message type it publishes: a built-in type's name (`Coalition`, ...) or a name of
    /// the component's own.
    #[serde(rename = "type")]
    pub message: String,
    /// Its JSON Schema file, relative to the graph file.
    pub schema: PathBuf,
}
