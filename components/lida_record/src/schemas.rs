//! The JSON schemas of the channels: a port's message type from the port table, its schema
//! generated from the Rust type; Foxglove's own; an "object" for the rest. Which type a channel
//! carries is the run's graph's to say ([`crate::Routes::schema`]).

use lida_graph::MessageType;
use schemars::schema_for;

/// A channel the recorder draws from the frames for Foxglove, on `lida/<run>/foxglove/<port>`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Drawing {
    /// The arena, boxes, robot and rays (`foxglove.SceneUpdate`).
    Scene,
    /// The robot's transform (`foxglove.FrameTransform`).
    Tf,
}

impl Drawing {
    /// The last chunk of its key.
    pub fn port(self) -> &'static str {
        match self {
            Drawing::Scene => "scene",
            Drawing::Tf => "tf",
        }
    }

    /// The drawing whose key ends in `port`.
    pub fn from_port(port: &str) -> Option<Self> {
        [Drawing::Scene, Drawing::Tf]
            .into_iter()
            .find(|d| d.port() == port)
    }
}

/// (schema name, JSON schema) of a Foxglove channel.
pub fn drawing_schema(drawing: Drawing) -> (String, String) {
    let (name, schema) = match drawing {
        Drawing::Scene => (
            "foxglove.SceneUpdate",
            schema_for!(crate::foxglove::SceneUpdate),
        ),
        Drawing::Tf => (
            "foxglove.FrameTransform",
            schema_for!(crate::foxglove::FrameTransform),
        ),
    };
    let schema = serde_json::to_string(&schema).unwrap_or_else(|_| "{}".into());
    (name.to_owned(), schema)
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
pub(crate) fn object(name: String) -> (String, String) {
    let schema = serde_json::json!({"title": name, "type": "object"}).to_string();
    (name, schema)
}
