//! The messages on the bus, as one closed enum, decoded by the port they arrive on. A payload
//! that does not decode is reported (naming its key) and dropped: it never reaches a module.

use crate::graph::{ComponentKind, Port};
use lida_core::{
    Behaviour, Broadcast, Coalition, Percept, SensorFrame, SensoryData, Situation, SmsCycle, Stamp,
    Stamped,
};
use lida_transport::{DecodeError, decode};

/// A decoded message.
#[derive(Clone, Debug, PartialEq)]
pub enum Message {
    /// environment/frame
    Frame(SensorFrame),
    /// sensory_memory/data
    Data(SensoryData),
    /// pam/percept
    Percept(Percept),
    /// csm/situation
    Situation(Stamped<Situation>),
    /// attention/coalition
    Coalition(Coalition),
    /// global_workspace/broadcast
    Broadcast(Stamped<Option<Broadcast>>),
    /// procedural_memory/behaviours
    Behaviours(Stamped<Vec<Behaviour>>),
    /// action_selection/behaviour
    Behaviour(Stamped<Option<Behaviour>>),
    /// sms/output
    Sms(SmsCycle),
}

impl Message {
    /// Decodes a payload that arrived on `key` from the port `from`.
    pub fn decode(from: Port, key: &str, payload: &[u8]) -> Result<Self, DecodeError> {
        use ComponentKind::*;
        Ok(match from.0 {
            Environment => Message::Frame(decode(key, payload)?),
            SensoryMemory => Message::Data(decode(key, payload)?),
            Pam => Message::Percept(decode(key, payload)?),
            Csm => Message::Situation(decode(key, payload)?),
            Attention => Message::Coalition(decode(key, payload)?),
            GlobalWorkspace => Message::Broadcast(decode(key, payload)?),
            ProceduralMemory => Message::Behaviours(decode(key, payload)?),
            ActionSelection => Message::Behaviour(decode(key, payload)?),
            Sms => Message::Sms(decode(key, payload)?),
        })
    }

    /// Free-run: an explicit "nothing came" for the SMS's input `index` (1: broadcast,
    /// 2: behaviour) at `stamp`.
    pub fn nothing_like(index: usize, stamp: &Stamp) -> Self {
        match index {
            1 => Message::Broadcast(Stamped {
                stamp: stamp.clone(),
                body: None,
            }),
            _ => Message::Behaviour(Stamped {
                stamp: stamp.clone(),
                body: None,
            }),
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
