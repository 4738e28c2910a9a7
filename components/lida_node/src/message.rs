//! The messages on the bus, as one closed enum, decoded by the type of the port they arrive
//! on (the port table's [`MessageType`]). A payload that does not decode is reported (naming
//! its key) and dropped: it never reaches a module.

use lida_core::{
    Behaviour, Broadcast, Coalition, Percept, SensorFrame, SensoryData, Situation, SmsCycle, Stamp,
    Stamped,
};
use lida_graph::MessageType;
use lida_transport::{DecodeError, decode};

/// A decoded message of the cycle.
#[derive(Clone, Debug, PartialEq)]
pub enum Message {
    /// [`MessageType::SensorFrame`]
    Frame(SensorFrame),
    /// [`MessageType::SensoryData`]
    Data(SensoryData),
    /// [`MessageType::Percept`]
    Percept(Percept),
    /// [`MessageType::Situation`]
    Situation(Stamped<Situation>),
    /// [`MessageType::Coalition`]
    Coalition(Coalition),
    /// [`MessageType::Broadcast`]
    Broadcast(Stamped<Option<Broadcast>>),
    /// [`MessageType::Behaviours`]
    Behaviours(Stamped<Vec<Behaviour>>),
    /// [`MessageType::Behaviour`]
    Behaviour(Stamped<Option<Behaviour>>),
    /// [`MessageType::SmsCycle`] (boxed: with its reward update it is the largest by far)
    Sms(Box<SmsCycle>),
}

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

impl Message {
    /// Decodes a payload of type `message` that arrived on `key`.
    pub fn decode(message: MessageType, key: &str, payload: &[u8]) -> Result<Self, MessageError> {
        use MessageType as T;
        Ok(match message {
            T::SensorFrame => Message::Frame(decode(key, payload)?),
            T::SensoryData => Message::Data(decode(key, payload)?),
            T::Percept => Message::Percept(decode(key, payload)?),
            T::Situation => Message::Situation(decode(key, payload)?),
            T::Coalition => Message::Coalition(decode(key, payload)?),
            T::Broadcast => Message::Broadcast(decode(key, payload)?),
            T::Behaviours => Message::Behaviours(decode(key, payload)?),
            T::Behaviour => Message::Behaviour(decode(key, payload)?),
            T::SmsCycle => Message::Sms(Box::new(decode(key, payload)?)),
            T::SubstepFrame | T::TrialEnd | T::RunReport | T::NodeStats => {
                return Err(NotACycleMessage {
                    key: key.to_owned(),
                    message: message.name(),
                }
                .into());
            }
        })
    }

    /// Free-run: an explicit "nothing came" of type `message` at `stamp`, for the inputs whose
    /// messages may say nothing (a broadcast, a behaviour); `None` for other types.
    pub fn nothing_like(message: MessageType, stamp: &Stamp) -> Option<Self> {
        let stamp = stamp.clone();
        match message {
            MessageType::Broadcast => Some(Message::Broadcast(Stamped { stamp, body: None })),
            MessageType::Behaviour => Some(Message::Behaviour(Stamped { stamp, body: None })),
            _ => None,
        }
    }

    /// The stamp it carries.
    pub fn stamp(&self) -> &Stamp {
        match self {
            Message::Frame(m) => &m.stamp,
            Message::Data(m) => &m.stamp,
            Message::Percept(m) => &m.stamp,
            Message::Situation(m) => &m.stamp,
            Message::Coalition(m) => &m.stamp,
            Message::Broadcast(m) => &m.stamp,
            Message::Behaviours(m) => &m.stamp,
            Message::Behaviour(m) => &m.stamp,
            Message::Sms(m) => &m.stamp,
        }
    }
}
