//! The messages on the bus, decoded by the type of the port they arrive on (the port table's
//! [`MessageType`]) into a typed body under its stamp ([`lida_runtime::Message`], the same the
//! in-process executor passes between modules). A payload that does not decode is reported
//! (naming its key) and dropped: it never reaches a module.

use lida_core::{Stamp, Stamped};
use lida_graph::MessageType;
pub use lida_runtime::{Body, Message};
use lida_transport::{DecodeError, decode as decode_as};

/// A message type that no component takes as an input of the cycle.
#[derive(Debug, thiserror::Error)]
#[error("`{key}`: {message} is not a message of the cycle")]
pub struct NotACycleMessage {
    /// The key it arrived on.
    pub key: String,
    /// Its type's name.
    pub message: &'static str,
}

/// Why a payload did not become a [`Message`].
#[derive(Debug, thiserror::Error)]
pub enum MessageError {
    /// It is not valid JSON of its type.
    #[error(transparent)]
    Decode(#[from] DecodeError),
    /// Its type is not one a component reads.
    #[error(transparent)]
    NotInCycle(#[from] NotACycleMessage),
}

/// Decodes a payload of type `message` that arrived on `key`.
pub fn decode(message: MessageType, key: &str, payload: &[u8]) -> Result<Message, MessageError> {
    fn get<T: serde::de::DeserializeOwned>(
        key: &str,
        payload: &[u8],
        wrap: fn(T) -> Body,
    ) -> Result<Message, MessageError> {
        Ok(decode_as::<Stamped<T>>(key, payload)?.map(wrap))
    }
    use MessageType as T;
    match message {
        T::SensorFrame => get(key, payload, Body::Frame),
        T::SensoryData => get(key, payload, Body::Data),
        T::Percept => get(key, payload, Body::Percept),
        T::Situation => get(key, payload, Body::Situation),
        T::Coalition => get(key, payload, Body::Coalition),
        T::Broadcast => get(key, payload, Body::Broadcast),
        T::Behaviours => get(key, payload, Body::Behaviours),
        T::Behaviour => get(key, payload, Body::Behaviour),
        T::SmsCycle => get(key, payload, |c| Body::Sms(Box::new(c))),
        T::SubstepFrame | T::TrialEnd | T::RunReport | T::NodeStats => Err(NotACycleMessage {
            key: key.to_owned(),
            message: message.name(),
        }
        .into()),
    }
}

/// Free-run: an explicit "nothing came" of type `message` at `stamp`, for the inputs whose
/// messages may say nothing (a coalition, a broadcast, a behaviour); `None` for others.
pub fn nothing_like(message: MessageType, stamp: &Stamp) -> Option<Message> {
    Body::nothing(message).map(|body| Stamped::new(stamp.clone(), body))
}
