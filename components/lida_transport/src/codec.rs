//! The wire encoding: every message is its serde struct as UTF-8 JSON, with the field names of
//! `lida_core::messages` (a subscriber in any language decodes it with a JSON parser).
//! JSON round-trips f64 exactly (shortest representation), so lockstep runs stay bit-identical.

use serde::Serialize;
use serde::de::DeserializeOwned;

/// Encodes a message.
pub fn encode<T: Serialize>(message: &T) -> Vec<u8> {
    // Serializing plain data structs to JSON cannot fail (no maps with non-string keys).
    serde_json::to_vec(message).unwrap_or_default()
}

/// A payload that is not the message its key promises.
#[derive(Debug, thiserror::Error)]
#[error("cannot decode the message on `{key}` as {expected}: {}{reason}", field_words(.field))]
pub struct DecodeError {
    /// The key it arrived on.
    pub key: String,
    /// The type expected (its name without the module path: `Coalition`).
    pub expected: &'static str,
    /// The field the parser stopped at, as a dotted path (`coalition.codelet`), if it got
    /// into one.
    pub field: Option<String>,
    /// What the parser said.
    pub reason: String,
}

fn field_words(field: &Option<String>) -> String {
    field
        .as_ref()
        .map(|f| format!("field `{f}`: "))
        .unwrap_or_default()
}

/// Decodes the payload that arrived on `key`.
pub fn decode<T: DeserializeOwned>(key: &str, payload: &[u8]) -> Result<T, DecodeError> {
    serde_json::from_slice(payload).map_err(|e| {
        // Decoded again on the error path only, to find where it failed (a missing field is
        // named by the parser; a wrong value only by its path).
        let mut json = serde_json::Deserializer::from_slice(payload);
        let path = serde_path_to_error::deserialize::<_, T>(&mut json)
            .err()
            .map(|e| e.path().to_string())
            .filter(|p| p != ".");
        let expected = std::any::type_name::<T>();
        DecodeError {
            key: key.to_owned(),
            expected: expected.rsplit("::").next().unwrap_or(expected),
            field: path,
            reason: e.to_string(),
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use lida_core::{BitSet, SensoryData, Stamp, Stamped};

    #[test]
    fn messages_round_trip_and_garbage_is_an_error() {
        let stamp = Stamp {
            step: 3,
            virtual_ns: 150_000_000,
            ..Stamp::default()
        };
        let data = Stamped::new(
            stamp,
            SensoryData {
                bits: BitSet(0b1010),
            },
        );
        let bytes = encode(&data);
        assert_eq!(decode::<Stamped<SensoryData>>("k", &bytes).unwrap(), data);
        let err = decode::<Stamped<SensoryData>>("lida/r/sensory_memory/data", b"\xff garbage")
            .unwrap_err();
        assert!(
            err.to_string().contains("lida/r/sensory_memory/data"),
            "{err}"
        );
    }

    /// A Coalition without its codelet hung a lockstep run: the error must say which field.
    #[test]
    fn a_missing_or_wrong_field_is_named() {
        let data = SensoryData { bits: BitSet(1) };
        let mut value = serde_json::to_value(data).unwrap();
        value["bits"] = serde_json::json!("many");
        let err = decode::<SensoryData>("k", value.to_string().as_bytes()).unwrap_err();
        assert_eq!(err.field.as_deref(), Some("bits"), "{err}");
        assert_eq!(err.expected, "SensoryData");
        assert!(err.to_string().contains("field `bits`"), "{err}");
        value.as_object_mut().unwrap().remove("bits");
        let err = decode::<SensoryData>("k", value.to_string().as_bytes()).unwrap_err();
        assert!(err.to_string().contains("missing field `bits`"), "{err}");
    }
}
