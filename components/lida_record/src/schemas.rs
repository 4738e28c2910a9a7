//! The JSON schema of the messages on each port: the port table's message type, its schema
//! generated from the Rust type.

use lida_graph::{ComponentKind, Direction, MessageType};
use schemars::schema_for;

/// The Foxglove channels a recorder derives from the frames, by their last key chunk.
pub const FOXGLOVE_SCENE: &str = "scene";
/// The robot's transform channel.
pub const FOXGLOVE_TF: &str = "tf";

/// (schema name, JSON schema) of the messages on `component/port`: the built-in kind's port
/// of that name (the default graph's instance names are the kinds'), Foxglove's channels, or
/// an object for anything else (trial ends, reports, stats, external components' ports).
pub fn schema_for_port(component: &str, port: &str) -> (String, String) {
    let message = ComponentKind::from_name(component)
        .and_then(|kind| kind.port(Direction::Output, port))
        .map(|spec| spec.message);
    if let Some(message) = message {
        return schema_of(message);
    }
    let foxglove = match (component, port) {
        ("foxglove", FOXGLOVE_SCENE) => Some((
            "foxglove.SceneUpdate",
            schema_for!(crate::foxglove::SceneUpdate),
        )),
        ("foxglove", FOXGLOVE_TF) => Some((
            "foxglove.FrameTransform",
            schema_for!(crate::foxglove::FrameTransform),
        )),
        _ => None,
    };
    match foxglove {
        Some((name, schema)) => (
            name.to_owned(),
            serde_json::to_string(&schema).unwrap_or_else(|_| "{}".into()),
        ),
        None => object(format!("lida.{component}.{port}")),
    }
}

/// (schema name, JSON schema) of a built-in message type.
pub fn schema_of(message: MessageType) -> (String, String) {
    let name = format!("lida.{}", message.name());
    match message.schema() {
        Some(schema) => (name, schema.to_string()),
        None => object(name),
    }
}

/// A schema that says only "an object", for types without a generated one.
fn object(name: String) -> (String, String) {
    let schema = serde_json::json!({"title": name, "type": "object"}).to_string();
    (name, schema)
}
