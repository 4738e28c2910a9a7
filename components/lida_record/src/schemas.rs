//! The JSON schemas of the channels: a port's message type from the port table, its schema
//! generated from the Rust type; an "object" for the rest (Foxglove's channels have the
//! SDK's protobuf schemas, `crate::view`). Which type a channel
//! carries is the run's graph's to say ([`crate::Routes::schema`]).

use lida_graph::MessageType;

/// (schema name, JSON schema) of a built-in message type.
pub fn schema_of(message: MessageType) -> (String, String) {
    let name = format!("lida.{}", message.name());
    match message.schema() {
        Some(schema) => (name, schema.to_string()),
        None => object(name),
    }
}

/// (schema name, JSON schema) of the `/lida/metrics` channel: one component's
/// [`lida_metrics::ComponentSample`].
pub fn metrics() -> (String, String) {
    let schema = schemars::schema_for!(lida_metrics::ComponentSample);
    (
        "lida.ComponentSample".to_owned(),
        serde_json::to_string(&schema).unwrap_or_default(),
    )
}

/// A schema that says only "an object", for types without a generated one.
pub(crate) fn object(name: String) -> (String, String) {
    let schema = serde_json::json!({"title": name, "type": "object"}).to_string();
    (name, schema)
}
