//! What Foxglove is shown of a run: the channels drawn from the run's messages, one mapping
//! that both the MCAP recorder and the live viewer (`lida view`, `--view`) use. A sensory
//! frame draws the scene (protobuf `foxglove.SceneUpdate`, with the sensor rays) and the
//! robot's transform (`foxglove.FrameTransform`); the SMS's reward event goes, as JSON, to
//! its FSM's channel (reward, β, Q before and after, n and s, the policy); a trial end to the
//! trial channel; a change of an FSM's learning-rate policy to the policy channel.
//!
//! The topics carry no run id (a recording or a viewer holds one run), so that one Foxglove
//! layout (`tools/foxglove/lida-layout.json`) opens any run.

use crate::foxglove::{SceneWriter, robot_transform};
use crate::route::{Route, Routes};
use foxglove::{Encode, Schema};
use lida_core::config::WorldConfig;
use lida_core::{SensorFrame, SmsCycle, Stamp, Stamped};
use lida_graph::{MessageType, PortType};
use std::collections::HashMap;

/// The scene's topic.
pub const SCENE_TOPIC: &str = "/lida/scene";
/// The robot transform's topic.
pub const TF_TOPIC: &str = "/lida/tf";
/// The trial ends' topic (the environment's `TrialEnd`: stamp and metrics).
pub const TRIAL_TOPIC: &str = "/lida/trial";
/// The learning-rate policy in force, per FSM, each time it changes.
pub const POLICY_TOPIC: &str = "/lida/policy";
/// The prefix of each FSM's topic (`/lida/fsm/<name>`: the SMS's `RewardEvent`s of that FSM).
pub const FSM_TOPIC_PREFIX: &str = "/lida/fsm/";

/// A channel drawn for Foxglove: its topic, the encoding of its messages and its schema.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ViewChannel {
    /// The topic.
    pub topic: String,
    /// `protobuf` or `json`.
    pub message_encoding: &'static str,
    /// The schema (`protobuf` from the Foxglove SDK, or `jsonschema`).
    pub schema: Schema,
}

impl ViewChannel {
    /// A drawn channel as a recording holds it: `None` if its topic is not a drawn one
    /// (`/lida/..`) or its encoding is neither `protobuf` nor `json`.
    pub fn recorded(
        topic: &str,
        message_encoding: &str,
        schema: (&str, &str, &[u8]),
    ) -> Option<Self> {
        if !topic.starts_with("/lida/") {
            return None;
        }
        let message_encoding = match message_encoding {
            "protobuf" => "protobuf",
            "json" => "json",
            _ => return None,
        };
        Some(Self {
            topic: topic.to_owned(),
            message_encoding,
            schema: Schema::new(schema.0, schema.1, schema.2.to_vec()),
        })
    }
}

/// Where each drawn message goes: its channel, its virtual time (ns) and its bytes.
pub type Emit<'a> = dyn FnMut(&ViewChannel, u64, &[u8]) + 'a;

/// The message `/lida/policy` carries: an FSM's learning-rate policy from the update of
/// (trial, step) on.
#[derive(Debug, serde::Serialize, schemars::JsonSchema)]
pub struct PolicyInForce<'a> {
    /// The trial of the update.
    pub trial: u32,
    /// The step of the rewarded command.
    pub step: u32,
    /// The FSM.
    pub fsm: &'a str,
    /// The policy's name.
    pub policy: &'a str,
}

/// Which channel of the [`Drawer`]'s.
#[derive(Clone, Copy)]
enum Slot {
    Scene = 0,
    Tf,
    Trial,
    Policy,
}

/// Turns a run's messages into the (channel, message) pairs Foxglove is shown.
pub struct Drawer {
    scenes: Option<SceneWriter>,
    /// Scene, transform, trial, policy, then one per FSM.
    channels: Vec<ViewChannel>,
    /// The FSMs' names in priority order (the index a `RewardEvent` names).
    fsms: Vec<String>,
    /// The channel of each FSM seen, by its index in the priority order.
    fsm_channels: HashMap<usize, usize>,
    /// The policy last in force per FSM.
    policies: HashMap<usize, String>,
    buffer: Vec<u8>,
}

fn protobuf<T: Encode>(topic: &str) -> ViewChannel {
    ViewChannel {
        topic: topic.to_owned(),
        message_encoding: "protobuf",
        schema: T::get_schema().unwrap_or_else(|| Schema::new("", "", Vec::new())),
    }
}

fn json(topic: &str, (name, schema): (String, String)) -> ViewChannel {
    ViewChannel {
        topic: topic.to_owned(),
        message_encoding: "json",
        schema: Schema::new(name, "jsonschema", schema.into_bytes()),
    }
}

impl Drawer {
    /// The drawer of a run in `world` (`None`: no scene) whose SMS has the FSMs `fsms`, in
    /// priority order.
    pub fn new(world: Option<WorldConfig>, fsms: Vec<String>) -> Self {
        let policy = schemars::schema_for!(PolicyInForce<'static>);
        let policy = serde_json::to_string(&policy).unwrap_or_else(|_| "{}".into());
        let mut drawer = Self {
            scenes: world.map(SceneWriter::new),
            channels: vec![
                protobuf::<foxglove::messages::SceneUpdate>(SCENE_TOPIC),
                protobuf::<foxglove::messages::FrameTransform>(TF_TOPIC),
                json(
                    TRIAL_TOPIC,
                    crate::schemas::schema_of(MessageType::TrialEnd),
                ),
                json(POLICY_TOPIC, ("lida.PolicyInForce".into(), policy)),
            ],
            fsms,
            fsm_channels: HashMap::new(),
            policies: HashMap::new(),
            buffer: Vec::new(),
        };
        for fsm in 0..drawer.fsms.len() {
            drawer.fsm_channel(fsm, None);
        }
        drawer
    }

    /// The drawer of a run whose configs are `world` and `agent` as TOML (a recording's run
    /// info); configs that do not parse draw nothing of theirs.
    pub fn from_toml(world: &str, agent: &str) -> Self {
        let fsms = toml::from_str::<lida_core::config::AgentConfig>(agent)
            .map(|a| a.sms.priority)
            .unwrap_or_default();
        Self::new(toml::from_str(world).ok(), fsms)
    }

    /// Every channel known so far (all of them but those of FSMs the configs did not name).
    pub fn channels(&self) -> &[ViewChannel] {
        &self.channels
    }

    /// The channel of FSM `fsm` (in priority order), named as the configs say, else as its
    /// update does (`seen`), else by its index.
    fn fsm_channel(&mut self, fsm: usize, seen: Option<&str>) -> usize {
        if let Some(c) = self.fsm_channels.get(&fsm) {
            return *c;
        }
        let name = match (self.fsms.get(fsm), seen) {
            (Some(name), _) => name.clone(),
            (None, Some(name)) => name.to_owned(),
            (None, None) => format!("fsm{fsm}"),
        };
        let schema = schemars::schema_for!(lida_core::Stamped<lida_core::RewardEvent>);
        let schema = (
            "lida.RewardEvent".to_owned(),
            serde_json::to_string(&schema).unwrap_or_else(|_| "{}".into()),
        );
        self.channels
            .push(json(&format!("{FSM_TOPIC_PREFIX}{name}"), schema));
        self.fsm_channels.insert(fsm, self.channels.len() - 1);
        self.channels.len() - 1
    }

    /// The scene and robot transform of a sensory frame.
    pub fn frame(&mut self, stamp: &Stamp, frame: &SensorFrame, emit: &mut Emit<'_>) {
        let t = stamp.virtual_ns;
        if let Some(scenes) = &self.scenes {
            self.buffer.clear();
            if scenes.scene(t, frame).encode(&mut self.buffer).is_ok() {
                emit(&self.channels[Slot::Scene as usize], t, &self.buffer);
            }
        }
        self.buffer.clear();
        if robot_transform(t, &frame.robot)
            .encode(&mut self.buffer)
            .is_ok()
        {
            emit(&self.channels[Slot::Tf as usize], t, &self.buffer);
        }
    }

    /// The reward event of the SMS cycle `stamp`, stamped, on its FSM's channel, and the
    /// FSM's policy if it changed.
    pub fn sms(&mut self, stamp: &Stamp, cycle: &SmsCycle, emit: &mut Emit<'_>) {
        let Some(event) = &cycle.reward else {
            return;
        };
        let t = stamp.virtual_ns;
        let seen = event.update.as_ref().map(|u| u.fsm.as_str());
        let channel = self.fsm_channel(event.fsm, seen);
        self.buffer.clear();
        let stamped = Stamped::new(stamp.clone(), event);
        if serde_json::to_writer(&mut self.buffer, &stamped).is_ok() {
            emit(&self.channels[channel], t, &self.buffer);
        }
        let Some(update) = &event.update else {
            return;
        };
        if self.policies.get(&event.fsm) == Some(&update.policy) {
            return;
        }
        self.policies.insert(event.fsm, update.policy.clone());
        let change = PolicyInForce {
            trial: update.trial,
            step: update.step,
            fsm: &update.fsm,
            policy: &update.policy,
        };
        self.buffer.clear();
        if serde_json::to_writer(&mut self.buffer, &change).is_ok() {
            emit(&self.channels[Slot::Policy as usize], t, &self.buffer);
        }
    }

    /// A trial end (the environment's `TrialEnd` as JSON), at virtual time `virtual_ns`.
    pub fn trial_end(&mut self, virtual_ns: u64, json: &[u8], emit: &mut Emit<'_>) {
        emit(&self.channels[Slot::Trial as usize], virtual_ns, json);
    }

    /// A message of the bus that is `input` ([`drawn`] says which are); undecodable ones are
    /// skipped.
    pub fn message(&mut self, input: Input, json: &[u8], emit: &mut Emit<'_>) {
        match input {
            Input::Frame => {
                if let Ok(frame) = serde_json::from_slice::<Stamped<SensorFrame>>(json) {
                    self.frame(&frame.stamp, &frame.body, emit);
                }
            }
            Input::Sms => {
                if let Ok(cycle) = serde_json::from_slice::<Stamped<SmsCycle>>(json) {
                    self.sms(&cycle.stamp, &cycle.body, emit);
                }
            }
            Input::Trial => {
                if let Some(t) = crate::recorder::stamp_time(json) {
                    self.trial_end(t, json, emit);
                }
            }
        }
    }
}

/// The messages a [`Drawer`] draws from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Input {
    /// The environment's sensory frame.
    Frame,
    /// The SMS's output.
    Sms,
    /// The environment's trial end.
    Trial,
}

/// What a message on a key that routes to `route` is to a [`Drawer`]: frames, the SMS's
/// output and the environment's trial ends are drawn, the rest is not.
pub fn drawn(routes: &Routes, route: Route) -> Option<Input> {
    match route {
        Route::Frame => Some(Input::Frame),
        Route::Port(id) => {
            // By the type of the port: what the SMS outputs, the environment's trial ends.
            let instance = routes.graph().instances.get(id.instance)?;
            instance.kind()?;
            match instance.outputs.get(id.output)?.message {
                PortType::Builtin(MessageType::SmsCycle) => Some(Input::Sms),
                PortType::Builtin(MessageType::TrialEnd) => Some(Input::Trial),
                _ => None,
            }
        }
        _ => None,
    }
}
