//! The typed messages of one cognitive cycle, in the order they flow (see ARCHITECTURE.md).
//!
//! Every message on a port is a [`Stamped`] body: `{"stamp": .., "body": ..}`, the [`Stamp`] of
//! the sensory cycle it belongs to and a payload type of this file, which carries no stamp of
//! its own (`null` where a component has nothing to say in a cycle). The documented wire
//! encoding is JSON with these field names; bit sets are unsigned integers
//! whose bit `i` is the `i`-th name of the run's [`crate::BitLayout`] (or of the agent's node
//! and structure lists, for percepts and situations).

use crate::{BitSet, Stamp};
use serde::{Deserialize, Serialize};

/// Pose of a body in the arena: position in metres, heading in radians (counter-clockwise
/// from +x).
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose2 {
    /// x in metres.
    pub x: f64,
    /// y in metres.
    pub y: f64,
    /// Heading in radians.
    pub heading: f64,
}

/// What the environment's sensors report at the end of a step (environment → Sensory Memory).
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SensorFrame {
    /// The sensor bits: NEAR/FAR per distance sensor, bump, stuck.
    pub bits: BitSet,
    /// Distance to the nearest hit per distance sensor, in metres (`None`: nothing in range).
    pub ranges: Vec<Option<f64>>,
    /// The robot's pose when sensed.
    pub robot: Pose2,
    /// The boxes' poses when sensed, in world order (for viewers and recordings).
    #[serde(default)]
    pub boxes: Vec<Pose2>,
}

/// The world after one physics substep (`environment/substeps`): the high-rate frame stream,
/// `time.substeps` of them per applied command. Between processes it travels as a `RawFrame`
/// (iceoryx2 or Zenoh bytes); recordings hold it as this JSON message.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SubstepFrame {
    /// Physics substep within the step, from 0.
    pub substep: u32,
    /// The robot's pose.
    pub robot: Pose2,
    /// The boxes' poses, in world order.
    pub boxes: Vec<Pose2>,
}

/// The boolean array held by Sensory Memory (Sensory Memory → SMS dorsal stream, → FD/PAM).
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SensoryData {
    /// The current bits.
    pub bits: BitSet,
}

/// The PAM nodes that feature detectors activated (PAM → CSM). Node `i` is bit `i`.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Percept {
    /// Active PAM nodes.
    pub nodes: BitSet,
}

/// The agent's understanding of the current situation (CSM → attention codelet): the active
/// nodes and the node structures the structure-building codelets built over them.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Situation {
    /// Active PAM nodes.
    pub nodes: BitSet,
    /// Structures built by structure-building codelets; bit `i` is the agent's `i`-th structure.
    pub structures: BitSet,
}

/// A coalition an attention codelet brings to the Global Workspace.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Coalition {
    /// Name of the attention codelet that formed it.
    pub codelet: String,
    /// The content brought to consciousness.
    pub content: Situation,
    /// Activation with which it competes.
    pub activation: f64,
}

/// The conscious broadcast (Global Workspace → SMS, → Procedural Memory).
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Broadcast {
    /// The attention codelet whose coalition won.
    pub codelet: String,
    /// The winning coalition's content.
    pub content: Situation,
    /// The winning coalition's activation.
    pub activation: f64,
}

/// A behaviour: instantiated by Procedural Memory, selected by Action Selection.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Behaviour {
    /// The behaviour's name (the motor plan the SMS executes for it).
    pub name: String,
    /// Activation of the scheme that instantiated it.
    pub activation: f64,
}

/// A motor command (SMS → environment). Index into the world's command list.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MotorCommand {
    /// Index of the command in the world's command list.
    pub command: usize,
    /// Index (in priority order) of the FSM that issued it.
    pub fsm: usize,
}

/// One reward update of an FSM's rewards database (eq. 1 of the paper), with the error memory
/// its learning-rate policy computed β from, as it was before this error was added.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RewardUpdate {
    /// Trial of the update (the cycle whose broadcast cued it).
    pub trial: u32,
    /// Step of the command being rewarded.
    pub step: u32,
    /// Name of the FSM that issued the command and learns from it.
    pub fsm: String,
    /// That FSM's state when the command was chosen (its state bits, packed).
    pub state: u64,
    /// Command name.
    pub command: String,
    /// Immediate reward from the FSM's reward schedule.
    pub reward: f64,
    /// That FSM's state in the percepts that followed.
    pub next_state: u64,
    /// Q(x, m) before the update.
    pub q_before: f64,
    /// E(y) = max over commands of Q(y, m).
    pub max_next_q: f64,
    /// The reward error r + γE(y) − Q(x, m).
    pub delta: f64,
    /// The learning rate used.
    pub beta: f64,
    /// Errors in the memory β was computed from, before this one (a count, fractional under
    /// a decaying memory; written as an integer when it is one).
    #[serde(serialize_with = "count::serialize")]
    pub n: f64,
    /// Sign switches in that memory before this error (as `n`).
    #[serde(serialize_with = "count::serialize")]
    pub s: f64,
    /// Q(x, m) after the update.
    pub q_after: f64,
    /// Name of the learning-rate policy in force.
    pub policy: String,
    /// Earlier updates of this entry (fsm, state, command), in this run.
    pub visits: u64,
}

/// Counts that may be fractional: integral values are written as JSON integers (as the
/// integer counts they generalize were), others as numbers.
mod count {
    /// Largest integer below which every f64 integer is exact.
    const EXACT: f64 = 9_007_199_254_740_992.0;

    pub fn serialize<S: serde::Serializer>(value: &f64, serializer: S) -> Result<S::Ok, S::Error> {
        let v = *value;
        if v.fract() == 0.0 && (0.0..EXACT).contains(&v) {
            serializer.serialize_u64(v as u64)
        } else {
            serializer.serialize_f64(v)
        }
    }
}

/// An immediate reward obtained by an FSM for a command (every selection mode earns rewards,
/// only the learned one updates Q).
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RewardEvent {
    /// Index of the FSM in priority order.
    pub fsm: usize,
    /// The reward.
    pub reward: f64,
    /// The Q update, in the learned mode.
    pub update: Option<RewardUpdate>,
    /// The attention codelet whose coalition won the broadcast that cued it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub codelet: Option<String>,
}

/// The one envelope of every message on a data port: the cycle's stamp and the payload. In
/// lockstep every component publishes exactly one message per cycle on each port, so
/// "nothing" is an explicit `null` body (`Stamped<Option<T>>`), never a missing message.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Stamped<T> {
    /// The sensory cycle.
    pub stamp: Stamp,
    /// The payload.
    pub body: T,
}

impl<T> Stamped<T> {
    /// `body` stamped with `stamp`.
    pub fn new(stamp: Stamp, body: T) -> Self {
        Self { stamp, body }
    }

    /// The same stamp over `f` of the body.
    pub fn map<U>(self, f: impl FnOnce(T) -> U) -> Stamped<U> {
        Stamped {
            stamp: self.stamp,
            body: f(self.body),
        }
    }
}

/// What the SMS did in one cycle (SMS → environment, and anyone listening).
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SmsCycle {
    /// Whether a conscious broadcast reached the SMS in this cycle.
    pub broadcast: bool,
    /// The attention codelet whose coalition won that broadcast.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub codelet: Option<String>,
    /// The motor command (none on a closing cycle or without a behaviour).
    pub command: Option<MotorCommand>,
    /// The reward the previous command earned, cued by this cycle's broadcast.
    pub reward: Option<RewardEvent>,
}
