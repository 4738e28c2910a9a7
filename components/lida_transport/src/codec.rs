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
#[error("cannot decode the message on `{key}` as {expected}: {reason}")]
pub struct DecodeError {
    /// The key it arrived on.
    pub key: String,
    /// The type expected.
    pub expected: &'static str,
    /// What the parser said.
    pub reason: String,
}

/// Decodes the payload that arrived on `key`.
pub fn decode<T: DeserializeOwned>(key: &str, payload: &[u8]) -> Result<T, DecodeError> {
    serde_json::from_slice(payload).map_err(|e| DecodeError {
        key: key.to_owned(),
        expected: std::any::type_name::<T>(),
        reason: e.to_string(),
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
}
