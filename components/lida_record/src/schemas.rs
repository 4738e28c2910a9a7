//! The JSON schema of the messages on each port, generated from the Rust types.

use lida_core::{
    Behaviour, Broadcast, Coalition, Percept, SensorFrame, SensoryData, Situation, SmsCycle,
    Stamped, SubstepFrame,
};
use schemars::schema_for;

/// (schema name, JSON schema) of the messages on `component/port`.
pub fn schema_for_port(component: &str, port: &str) -> (String, String) {
    let (name, schema) = match (component, port) {
        ("environment", "frame") => ("lida.SensorFrame", schema_for!(SensorFrame)),
        ("environment", "substeps") => ("lida.SubstepFrame", schema_for!(SubstepFrame)),
        ("sensory_memory", "data") => ("lida.SensoryData", schema_for!(SensoryData)),
        ("pam", "percept") => ("lida.Percept", schema_for!(Percept)),
        ("csm", "situation") => ("lida.Stamped<Situation>", schema_for!(Stamped<Situation>)),
        ("attention", "coalition") => ("lida.Coalition", schema_for!(Coalition)),
        ("global_workspace", "broadcast") => (
            "lida.Stamped<Option<Broadcast>>",
            schema_for!(Stamped<Option<Broadcast>>),
        ),
        ("procedural_memory", "behaviours") => (
            "lida.Stamped<Vec<Behaviour>>",
            schema_for!(Stamped<Vec<Behaviour>>),
        ),
        ("action_selection", "behaviour") => (
            "lida.Stamped<Option<Behaviour>>",
            schema_for!(Stamped<Option<Behaviour>>),
        ),
        ("sms", "output") => ("lida.SmsCycle", schema_for!(SmsCycle)),
        ("foxglove", "scene") => (
            "foxglove.SceneUpdate",
            schema_for!(crate::foxglove::SceneUpdate),
        ),
        ("foxglove", "tf") => (
            "foxglove.FrameTransform",
            schema_for!(crate::foxglove::FrameTransform),
        ),
        _ => {
            // Ports whose types live above the core (trial ends, reports, stats): an object.
            let name = format!("lida.{component}.{port}");
            let schema = serde_json::json!({"title": name, "type": "object"}).to_string();
            return (name, schema);
        }
    };
    (
        name.to_owned(),
        serde_json::to_string(&schema).unwrap_or_else(|_| "{}".into()),
    )
}
