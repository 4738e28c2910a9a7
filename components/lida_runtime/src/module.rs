//! The one module interface: every kind of the registry ([`crate::registry`]) is built from its
//! config into a `Box<dyn Module>`, and every executor (in process, a node) runs it the same
//! way: told when a trial starts, handed the bodies of one cycle's inputs under the cycle's
//! stamp, it writes one body per output; its lasting state is a serde snapshot.

use crate::checkpoint::{CheckpointError, ModuleState};
use lida_core::{
    Behaviour, Broadcast, Coalition, Percept, SensorFrame, SensoryData, Situation, SmsCycle, Stamp,
    Stamped,
};
use lida_graph::MessageType;
use std::sync::Arc;

/// The body of a message of the cycle, typed: one variant per [`MessageType`] of the cycle.
/// On the bus it travels as `{"stamp": .., "body": ..}` ([`Body::encode`]).
#[derive(Clone, Debug, PartialEq)]
pub enum Body {
    /// [`MessageType::SensorFrame`].
    Frame(SensorFrame),
    /// [`MessageType::SensoryData`].
    Data(SensoryData),
    /// [`MessageType::Percept`].
    Percept(Percept),
    /// [`MessageType::Situation`].
    Situation(Situation),
    /// [`MessageType::Coalition`] (`None`: the codelet has nothing to say).
    Coalition(Option<Coalition>),
    /// [`MessageType::Broadcast`] (`None`: no broadcast).
    Broadcast(Option<Broadcast>),
    /// [`MessageType::Behaviours`].
    Behaviours(Vec<Behaviour>),
    /// [`MessageType::Behaviour`] (`None`: nothing selected).
    Behaviour(Option<Behaviour>),
    /// [`MessageType::SmsCycle`] (boxed: with its reward update it is the largest by far).
    Sms(Box<SmsCycle>),
}

/// A decoded message of the cycle: a typed body under its stamp.
pub type Message = Stamped<Body>;

impl Body {
    /// Writes `{"stamp": stamp, "body": self}` as JSON into `out`.
    pub fn encode(&self, stamp: &Stamp, out: &mut Vec<u8>) -> Result<(), serde_json::Error> {
        /// `Stamped` over borrowed parts: the same JSON, nothing copied.
        #[derive(serde::Serialize)]
        struct Envelope<'a, T> {
            stamp: &'a Stamp,
            body: &'a T,
        }
        fn put<T: serde::Serialize>(
            stamp: &Stamp,
            body: &T,
            out: &mut Vec<u8>,
        ) -> Result<(), serde_json::Error> {
            serde_json::to_writer(out, &Envelope { stamp, body })
        }
        match self {
            Body::Frame(b) => put(stamp, b, out),
            Body::Data(b) => put(stamp, b, out),
            Body::Percept(b) => put(stamp, b, out),
            Body::Situation(b) => put(stamp, b, out),
            Body::Coalition(b) => put(stamp, b, out),
            Body::Broadcast(b) => put(stamp, b, out),
            Body::Behaviours(b) => put(stamp, b, out),
            Body::Behaviour(b) => put(stamp, b, out),
            Body::Sms(b) => put(stamp, b, out),
        }
    }

    /// Reads the body of a message of type `message` from its envelope's JSON.
    pub fn decode(message: MessageType, json: &[u8]) -> Result<Option<Message>, serde_json::Error> {
        fn get<T: serde::de::DeserializeOwned>(
            json: &[u8],
            wrap: fn(T) -> Body,
        ) -> Result<Option<Message>, serde_json::Error> {
            let m: Stamped<T> = serde_json::from_slice(json)?;
            Ok(Some(m.map(wrap)))
        }
        use MessageType as T;
        match message {
            T::SensorFrame => get(json, Body::Frame),
            T::SensoryData => get(json, Body::Data),
            T::Percept => get(json, Body::Percept),
            T::Situation => get(json, Body::Situation),
            T::Coalition => get(json, Body::Coalition),
            T::Broadcast => get(json, Body::Broadcast),
            T::Behaviours => get(json, Body::Behaviours),
            T::Behaviour => get(json, Body::Behaviour),
            T::SmsCycle => get(json, |c| Body::Sms(Box::new(c))),
            T::SubstepFrame | T::TrialEnd | T::RunReport | T::NodeStats => Ok(None),
        }
    }

    /// An explicit "nothing" of type `message`, for the types whose body may say nothing (a
    /// coalition, a broadcast, a behaviour); `None` for the others.
    pub fn nothing(message: MessageType) -> Option<Self> {
        match message {
            MessageType::Coalition => Some(Body::Coalition(None)),
            MessageType::Broadcast => Some(Body::Broadcast(None)),
            MessageType::Behaviour => Some(Body::Behaviour(None)),
            _ => None,
        }
    }
}

/// The bodies of one cycle's inputs, by the kind's input port (in the port table's order); a
/// port that takes many sources (fan-in) has them in the graph's order.
#[derive(Clone, Copy, Debug)]
pub struct Inputs<'a> {
    slots: &'a [Option<Body>],
    ports: &'a [Vec<usize>],
    /// Each slot's own stamp, where it may differ from the cycle's (free-run); empty: every
    /// input is of the cycle.
    stamps: &'a [Stamp],
}

impl<'a> Inputs<'a> {
    /// The inputs of port `p` are `slots[i]` for each `i` of `ports[p]`, all of the cycle.
    pub fn new(slots: &'a [Option<Body>], ports: &'a [Vec<usize>]) -> Self {
        Self {
            slots,
            ports,
            stamps: &[],
        }
    }

    /// As [`Inputs::new`], with `stamps[i]` the stamp `slots[i]` came with (free-run combines
    /// inputs of different cycles).
    pub fn with_stamps(
        slots: &'a [Option<Body>],
        ports: &'a [Vec<usize>],
        stamps: &'a [Stamp],
    ) -> Self {
        Self {
            slots,
            ports,
            stamps,
        }
    }

    /// The stamp the (first) message on `port` came with, if it is not simply the cycle's.
    pub fn stamp(&self, port: usize) -> Option<&'a Stamp> {
        let first = *self.ports.get(port)?.first()?;
        self.stamps.get(first)
    }

    /// The (first) body on input port `port`.
    pub fn one(&self, port: usize) -> Result<&'a Body, ModuleError> {
        self.all(port)
            .next()
            .ok_or(ModuleError::MissingInput { port })
    }

    /// Every body on input port `port`, in the graph's order of its sources.
    pub fn all(&self, port: usize) -> impl Iterator<Item = &'a Body> + 'a {
        let slots = self.slots;
        self.ports
            .get(port)
            .map_or(&[][..], Vec::as_slice)
            .iter()
            .filter_map(move |&i| slots.get(i)?.as_ref())
    }
}

/// Why a module could not process a cycle.
#[derive(Debug, thiserror::Error)]
pub enum ModuleError {
    /// An input port had no message (cannot happen in a resolved graph's schedule).
    #[error("no message on input {port}")]
    MissingInput {
        /// The port's index.
        port: usize,
    },
    /// A message of another type than the port's (cannot happen with the graph's decoding).
    #[error("input {port}: a message of another type than the port's")]
    WrongType {
        /// The port's index.
        port: usize,
    },
    /// The SMS's learning-rate policy gave a β that is not finite in [0, 1].
    #[error("sms: {0}")]
    Policy(#[from] lida_sms::PolicyError),
}

/// A module's lasting state, taken at a trial's start by a copy and turned into its JSON
/// ([`ModuleState`]) later, off the run's thread.
pub trait Snapshot: Send + Sync + std::fmt::Debug {
    /// Its JSON.
    fn state(&self) -> Result<ModuleState, serde_json::Error>;
}

impl<T: serde::Serialize + Send + Sync + std::fmt::Debug> Snapshot for T {
    fn state(&self) -> Result<ModuleState, serde_json::Error> {
        ModuleState::of(self)
    }
}

/// A snapshot, shared (cheap to clone into a pending checkpoint).
pub type SharedSnapshot = Arc<dyn Snapshot>;

/// A module of the cognitive cycle behind one interface: built by its kind's constructor in
/// the registry from its config section, it never touches a transport, a clock or a global
/// random generator.
pub trait Module: Send + std::fmt::Debug {
    /// Called before the first cycle of every trial (state that lives across trials stays).
    fn start_trial(&mut self, _trial: u32) {}

    /// Processes the inputs of the cycle `stamp`; pushes one body per output port onto `out`,
    /// in the port table's order.
    fn process(
        &mut self,
        stamp: &Stamp,
        inputs: &Inputs<'_>,
        out: &mut Vec<Body>,
    ) -> Result<(), ModuleError>;

    /// The state that lasts across trials (`None`: it keeps none).
    fn snapshot(&self) -> Result<Option<SharedSnapshot>, serde_json::Error> {
        Ok(None)
    }

    /// Puts a [`Module::snapshot`]'s state back into a freshly built module.
    fn restore(&mut self, _state: &ModuleState) -> Result<(), CheckpointError> {
        Ok(())
    }

    /// The Sensory Motor System, if this module is one (live policy switches, the FSM a run
    /// tracks).
    fn sms(&mut self) -> Option<&mut lida_sms::SensoryMotorSystem> {
        None
    }
}

/// The body of `input` as its expected variant, or [`ModuleError::WrongType`].
#[macro_export]
macro_rules! expect_body {
    ($inputs:expr, $port:expr, $variant:ident) => {
        match $inputs.one($port)? {
            $crate::module::Body::$variant(b) => b,
            _ => return Err($crate::module::ModuleError::WrongType { port: $port }),
        }
    };
}
