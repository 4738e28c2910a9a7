//! The port table: every built-in component kind, the ports it reads and publishes, and the
//! message type on each. This is the one home of these facts: the node and in-process wiring,
//! message decoding, the recorder's channels and schemas, `@describe` and `lida graph` all
//! read them from here. Adding a port is one row of [`ports!`]; adding a module is a
//! [`ComponentKind`] variant, its adapter, and its rows.

/// A built-in component kind: one module of the agent (or the world) with fixed ports.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ComponentKind {
    /// The rapier world; owns time and drives the lockstep.
    Environment,
    /// Sensory Memory.
    SensoryMemory,
    /// Feature detectors and PAM.
    Pam,
    /// Current Situational Model and structure-building codelets.
    Csm,
    /// The whole-situation attention codelet.
    Attention,
    /// The Global Workspace.
    GlobalWorkspace,
    /// Procedural Memory.
    ProceduralMemory,
    /// Action Selection.
    ActionSelection,
    /// The Sensory Motor System.
    Sms,
    /// An expectation codelet: brings a failed expectation to the Global Workspace.
    Expectation,
}

impl ComponentKind {
    /// Every kind, in data-flow order.
    pub const ALL: [ComponentKind; 10] = [
        ComponentKind::Environment,
        ComponentKind::SensoryMemory,
        ComponentKind::Pam,
        ComponentKind::Csm,
        ComponentKind::Attention,
        ComponentKind::GlobalWorkspace,
        ComponentKind::ProceduralMemory,
        ComponentKind::ActionSelection,
        ComponentKind::Sms,
        ComponentKind::Expectation,
    ];

    /// The kind's name in graph files (and the instance name of the default graph).
    pub fn name(self) -> &'static str {
        match self {
            ComponentKind::Environment => "environment",
            ComponentKind::SensoryMemory => "sensory_memory",
            ComponentKind::Pam => "pam",
            ComponentKind::Csm => "csm",
            ComponentKind::Attention => "attention",
            ComponentKind::GlobalWorkspace => "global_workspace",
            ComponentKind::ProceduralMemory => "procedural_memory",
            ComponentKind::ActionSelection => "action_selection",
            ComponentKind::Sms => "sms",
            ComponentKind::Expectation => "expectation",
        }
    }

    /// Every kind's name, in data-flow order.
    pub fn names() -> impl Iterator<Item = &'static str> {
        Self::ALL.into_iter().map(Self::name)
    }

    /// The kind called `name`.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|c| c.name() == name)
    }

    /// Whether it owns time: the environment, which stamps every cycle and closes the loop
    /// (executors drive it themselves; every other kind is a module of the registry).
    pub fn owns_time(self) -> bool {
        self == ComponentKind::Environment
    }

    /// Its input ports, in the order its adapter takes them.
    pub fn inputs(self) -> impl Iterator<Item = &'static PortSpec> {
        PORTS
            .iter()
            .filter(move |p| p.kind == self && p.direction == Direction::Input)
    }

    /// Its output ports (one message per cycle on each, in lockstep).
    pub fn outputs(self) -> impl Iterator<Item = &'static PortSpec> {
        PORTS
            .iter()
            .filter(move |p| p.kind == self && p.direction == Direction::Output)
    }

    /// Its port called `name` in `direction`.
    pub fn port(self, direction: Direction, name: &str) -> Option<&'static PortSpec> {
        PORTS
            .iter()
            .find(|p| p.kind == self && p.direction == direction && p.name == name)
    }
}

/// The type of the messages on a port. Every message of the cycle is a
/// `lida_core::Stamped<B>`, `{"stamp": .., "body": ..}`, whose body `B` is named by
/// [`MessageType::body`]; trial ends, reports and stats live above the core.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MessageType {
    /// Body `lida_core::SensorFrame`.
    SensorFrame,
    /// Body `lida_core::SubstepFrame`.
    SubstepFrame,
    /// Body `lida_core::SensoryData`.
    SensoryData,
    /// Body `lida_core::Percept`.
    Percept,
    /// Body `lida_core::Situation`.
    Situation,
    /// Body `Option<Coalition>` (`null`: the codelet has nothing to say this cycle).
    Coalition,
    /// Body `Option<Broadcast>` (`null`: no broadcast this cycle).
    Broadcast,
    /// Body `Vec<Behaviour>`.
    Behaviours,
    /// Body `Option<Behaviour>` (`null`: nothing selected).
    Behaviour,
    /// Body `lida_core::SmsCycle`.
    SmsCycle,
    /// The end of a trial with its metrics (`lida_node::environment::TrialEnd`).
    TrialEnd,
    /// The run's report (`lida_runtime::RunReport`).
    RunReport,
    /// What a component did over a run (`lida_node::node::NodeStats`).
    NodeStats,
}

impl MessageType {
    /// Every type.
    pub const ALL: [MessageType; 13] = [
        MessageType::SensorFrame,
        MessageType::SubstepFrame,
        MessageType::SensoryData,
        MessageType::Percept,
        MessageType::Situation,
        MessageType::Coalition,
        MessageType::Broadcast,
        MessageType::Behaviours,
        MessageType::Behaviour,
        MessageType::SmsCycle,
        MessageType::TrialEnd,
        MessageType::RunReport,
        MessageType::NodeStats,
    ];

    /// The type's name, as graph files and `lida graph` write it.
    pub fn name(self) -> &'static str {
        match self {
            MessageType::SensorFrame => "SensorFrame",
            MessageType::SubstepFrame => "SubstepFrame",
            MessageType::SensoryData => "SensoryData",
            MessageType::Percept => "Percept",
            MessageType::Situation => "Situation",
            MessageType::Coalition => "Coalition",
            MessageType::Broadcast => "Broadcast",
            MessageType::Behaviours => "Behaviours",
            MessageType::Behaviour => "Behaviour",
            MessageType::SmsCycle => "SmsCycle",
            MessageType::TrialEnd => "TrialEnd",
            MessageType::RunReport => "RunReport",
            MessageType::NodeStats => "NodeStats",
        }
    }

    /// The Rust type of the body of its `Stamped` envelope (`None` for trial ends, reports
    /// and stats, which are no envelopes).
    pub fn body(self) -> Option<&'static str> {
        Some(match self {
            MessageType::SensorFrame => "SensorFrame",
            MessageType::SubstepFrame => "SubstepFrame",
            MessageType::SensoryData => "SensoryData",
            MessageType::Percept => "Percept",
            MessageType::Situation => "Situation",
            MessageType::Coalition => "Option<Coalition>",
            MessageType::Broadcast => "Option<Broadcast>",
            MessageType::Behaviours => "Vec<Behaviour>",
            MessageType::Behaviour => "Option<Behaviour>",
            MessageType::SmsCycle => "SmsCycle",
            MessageType::TrialEnd | MessageType::RunReport | MessageType::NodeStats => {
                return None;
            }
        })
    }

    /// The type called `name`.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|t| t.name() == name)
    }

    /// The JSON schema of the type, generated from its Rust definition (`None` for the types
    /// that live above the core: trial ends, reports and stats).
    #[cfg(feature = "schema")]
    pub fn schema(self) -> Option<serde_json::Value> {
        use lida_core::{
            Behaviour, Broadcast, Coalition, Percept, SensorFrame, SensoryData, Situation,
            SmsCycle, Stamped, SubstepFrame,
        };
        use schemars::schema_for;
        let schema = match self {
            MessageType::SensorFrame => schema_for!(Stamped<SensorFrame>),
            MessageType::SubstepFrame => schema_for!(Stamped<SubstepFrame>),
            MessageType::SensoryData => schema_for!(Stamped<SensoryData>),
            MessageType::Percept => schema_for!(Stamped<Percept>),
            MessageType::Situation => schema_for!(Stamped<Situation>),
            MessageType::Coalition => schema_for!(Stamped<Option<Coalition>>),
            MessageType::Broadcast => schema_for!(Stamped<Option<Broadcast>>),
            MessageType::Behaviours => schema_for!(Stamped<Vec<Behaviour>>),
            MessageType::Behaviour => schema_for!(Stamped<Option<Behaviour>>),
            MessageType::SmsCycle => schema_for!(Stamped<SmsCycle>),
            MessageType::TrialEnd | MessageType::RunReport | MessageType::NodeStats => {
                return None;
            }
        };
        serde_json::to_value(schema).ok()
    }
}

/// Whether a component reads or publishes a port.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Direction {
    /// The component reads it (wired in the graph to another component's output).
    Input,
    /// The component publishes it, on `lida/<run>/<instance>/<port>`.
    Output,
}

impl Direction {
    /// "input" or "output", for messages.
    pub fn name(self) -> &'static str {
        match self {
            Direction::Input => "input",
            Direction::Output => "output",
        }
    }
}

/// One row of the port table.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct PortSpec {
    /// The kind it belongs to.
    pub kind: ComponentKind,
    /// Read or published.
    pub direction: Direction,
    /// Its name: the last chunk of its key for an output, the key in the graph's `inputs`
    /// table for an input.
    pub name: &'static str,
    /// The messages on it.
    pub message: MessageType,
    /// What it carries, for `lida graph` and the docs.
    pub doc: &'static str,
    /// Whether it is part of the lockstep cycle: one message per cycle (`false`: trial ends,
    /// reports, substep frames).
    pub per_cycle: bool,
    /// An input that takes many sources (fan-in): a list of outputs in the graph, one message
    /// from each per cycle, in the list's order.
    pub fan_in: bool,
}

/// Defines one constant per port and [`PORTS`], the table of them all, from one row each.
macro_rules! ports {
    ($($konst:ident: $kind:ident $dir:ident $name:literal $ty:ident $per_cycle:literal $($many:ident)? $doc:literal;)*) => {
        $(
            #[doc = $doc]
            pub const $konst: PortSpec = PortSpec {
                kind: ComponentKind::$kind,
                direction: Direction::$dir,
                name: $name,
                message: MessageType::$ty,
                doc: $doc,
                per_cycle: $per_cycle,
                fan_in: ports!(@many $($many)?),
            };
        )*
        /// Every port of every built-in kind, inputs of a kind in the order its adapter takes
        /// them.
        pub const PORTS: &[PortSpec] = &[$($konst),*];
    };
    (@many many) => { true };
    (@many) => { false };
}

ports! {
    ENVIRONMENT_MOTOR: Environment Input "motor" SmsCycle true
        "The SMS's cycle: the motor command to apply (none on a closing cycle).";
    ENVIRONMENT_FRAME: Environment Output "frame" SensorFrame true
        "What the sensors report at the end of a step; stamps the cycle.";
    ENVIRONMENT_SUBSTEPS: Environment Output "substeps" SubstepFrame false
        "The world after each physics substep (the high-rate frame stream).";
    ENVIRONMENT_TRIAL: Environment Output "trial" TrialEnd false
        "The end of a trial, with its metrics.";
    ENVIRONMENT_REPORT: Environment Output "report" RunReport false
        "The run's report, once, at its end.";
    SENSORY_MEMORY_FRAME: SensoryMemory Input "frame" SensorFrame true
        "The environment's frame.";
    SENSORY_MEMORY_DATA: SensoryMemory Output "data" SensoryData true
        "The sensory bits it holds.";
    PAM_DATA: Pam Input "data" SensoryData true
        "Sensory Memory's bits.";
    PAM_PERCEPT: Pam Output "percept" Percept true
        "The PAM nodes its feature detectors activated.";
    CSM_PERCEPT: Csm Input "percept" Percept true
        "PAM's percept.";
    CSM_SITUATION: Csm Output "situation" Situation true
        "The current situation: active nodes and the structures built over them.";
    ATTENTION_SITUATION: Attention Input "situation" Situation true
        "The CSM's situation.";
    ATTENTION_COALITION: Attention Output "coalition" Coalition true
        "The coalition it brings to the Global Workspace (null: nothing to say).";
    GLOBAL_WORKSPACE_COALITION: GlobalWorkspace Input "coalition" Coalition true many
        "The attention codelets' coalitions (one or a list of sources, in competition order).";
    GLOBAL_WORKSPACE_BROADCAST: GlobalWorkspace Output "broadcast" Broadcast true
        "The conscious broadcast (null: none this cycle).";
    PROCEDURAL_MEMORY_BROADCAST: ProceduralMemory Input "broadcast" Broadcast true
        "The Global Workspace's broadcast.";
    PROCEDURAL_MEMORY_BEHAVIOURS: ProceduralMemory Output "behaviours" Behaviours true
        "The behaviours its schemes instantiated.";
    ACTION_SELECTION_BEHAVIOURS: ActionSelection Input "behaviours" Behaviours true
        "Procedural Memory's candidates.";
    ACTION_SELECTION_BEHAVIOUR: ActionSelection Output "behaviour" Behaviour true
        "The selected behaviour (null: none).";
    SMS_DORSAL: Sms Input "dorsal" SensoryData true
        "Sensory Memory's bits (the dorsal stream).";
    SMS_BROADCAST: Sms Input "broadcast" Broadcast true
        "The conscious broadcast that cues the reward update.";
    SMS_BEHAVIOUR: Sms Input "behaviour" Behaviour true
        "Action Selection's behaviour.";
    SMS_OUTPUT: Sms Output "output" SmsCycle true
        "What the SMS did: the motor command and the reward the last command earned.";
    EXPECTATION_SITUATION: Expectation Input "situation" Situation true
        "The CSM's situation, this cycle's (the last one's it remembers).";
    EXPECTATION_COALITION: Expectation Output "coalition" Coalition true
        "A failed expectation's coalition (null: met, or none raised).";
}

/// The port every component (built-in or not) publishes once when the run stops: its
/// [`MessageType::NodeStats`].
pub const STATS_PORT: &str = "stats";

/// The port a stateful component (and the environment, for its accounting) publishes its
/// checkpoint on at the start of every trial: a `lida_runtime::ComponentCheckpoint` as JSON.
pub const CHECKPOINT_PORT: &str = "checkpoint";

/// The SMS's port for live learning-rate switch requests (`lida policy set`): JSON
/// `lida_sms::SwitchRequest`s, outside the cycle.
pub const SWITCH_PORT: &str = "learning_rate";
/// The SMS's port for the switches it applied, each with the stamp it took effect at
/// (`lida_sms::AppliedSwitch`): what a replay declares to reproduce the run.
pub const APPLIED_PORT: &str = "learning_rate/applied";
/// The SMS's port for the switch requests it refused (`lida_sms::SwitchRejected`).
pub const REJECTED_PORT: &str = "learning_rate/rejected";

/// Every built-in instance's port for live parameter requests (`lida param set`): JSON
/// `lida_runtime::ParamRequest`s, outside the cycle.
pub const PARAM_PORT: &str = "param";
/// The changes an instance made, each with the stamp of its first cycle under the new value
/// (`lida_runtime::ParamChange`): events of the trace, the report and the recording, which a
/// replay applies again there.
pub const PARAM_APPLIED_PORT: &str = "param/applied";
/// The parameter requests an instance refused (`lida_runtime::ParamRejected`).
pub const PARAM_REJECTED_PORT: &str = "param/rejected";
/// The queryable of an instance's parameters as they are now (`lida param get`).
pub const PARAM_QUERY: &str = "@params";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_rows_are_unique() {
        for kind in ComponentKind::ALL {
            assert_eq!(ComponentKind::from_name(kind.name()), Some(kind));
            assert!(kind.outputs().count() >= 1, "{kind:?} publishes nothing");
        }
        for t in MessageType::ALL {
            assert_eq!(MessageType::from_name(t.name()), Some(t));
        }
        for (i, a) in PORTS.iter().enumerate() {
            for b in &PORTS[i + 1..] {
                assert!(
                    (a.kind, a.direction, a.name) != (b.kind, b.direction, b.name),
                    "{a:?} twice"
                );
            }
        }
    }

    #[test]
    fn every_input_type_is_published_by_some_kind() {
        for input in PORTS.iter().filter(|p| p.direction == Direction::Input) {
            assert!(
                PORTS
                    .iter()
                    .any(|o| o.direction == Direction::Output && o.message == input.message),
                "nobody publishes {:?}",
                input.message
            );
        }
        let sms: Vec<_> = ComponentKind::Sms.inputs().map(|p| p.name).collect();
        assert_eq!(
            sms,
            [SMS_DORSAL.name, SMS_BROADCAST.name, SMS_BEHAVIOUR.name]
        );
    }
}
