//! The component graph of ARCHITECTURE.md's data flow: every component, the ports it publishes and
//! the ports it reads. One table, used by the nodes, the launcher and `lida graph`.

/// A component of the distributed runtime.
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
}

/// A port another component publishes: (component, port).
pub type Port = (ComponentKind, &'static str);

impl ComponentKind {
    /// Every component, in data-flow order.
    pub const ALL: [ComponentKind; 9] = [
        ComponentKind::Environment,
        ComponentKind::SensoryMemory,
        ComponentKind::Pam,
        ComponentKind::Csm,
        ComponentKind::Attention,
        ComponentKind::GlobalWorkspace,
        ComponentKind::ProceduralMemory,
        ComponentKind::ActionSelection,
        ComponentKind::Sms,
    ];

    /// The name used in key expressions and on the command line.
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
        }
    }

    /// The component called `name`.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|c| c.name() == name)
    }

    /// The ports it publishes (one message per cycle on each, in lockstep).
    pub fn outputs(self) -> &'static [&'static str] {
        match self {
            ComponentKind::Environment => &["frame", "trial", "report"],
            ComponentKind::SensoryMemory => &["data"],
            ComponentKind::Pam => &["percept"],
            ComponentKind::Csm => &["situation"],
            ComponentKind::Attention => &["coalition"],
            ComponentKind::GlobalWorkspace => &["broadcast"],
            ComponentKind::ProceduralMemory => &["behaviours"],
            ComponentKind::ActionSelection => &["behaviour"],
            ComponentKind::Sms => &["output"],
        }
    }

    /// The ports it reads, in the order its adapter takes them.
    pub fn inputs(self) -> &'static [Port] {
        use ComponentKind::*;
        match self {
            Environment => &[(Sms, "output")],
            SensoryMemory => &[(Environment, "frame")],
            Pam => &[(SensoryMemory, "data")],
            Csm => &[(Pam, "percept")],
            Attention => &[(Csm, "situation")],
            GlobalWorkspace => &[(Attention, "coalition")],
            ProceduralMemory => &[(GlobalWorkspace, "broadcast")],
            ActionSelection => &[(ProceduralMemory, "behaviours")],
            Sms => &[
                (SensoryMemory, "data"),
                (GlobalWorkspace, "broadcast"),
                (ActionSelection, "behaviour"),
            ],
        }
    }

    /// The Rust type of the messages on its port `port` (for docs and `lida graph`).
    pub fn message_type(self, port: &str) -> &'static str {
        match (self, port) {
            (ComponentKind::Environment, "frame") => "SensorFrame",
            (ComponentKind::Environment, "trial") => "TrialEnd",
            (ComponentKind::Environment, "report") => "RunReport",
            (ComponentKind::SensoryMemory, _) => "SensoryData",
            (ComponentKind::Pam, _) => "Percept",
            (ComponentKind::Csm, _) => "Stamped<Situation>",
            (ComponentKind::Attention, _) => "Coalition",
            (ComponentKind::GlobalWorkspace, _) => "Stamped<Option<Broadcast>>",
            (ComponentKind::ProceduralMemory, _) => "Stamped<Vec<Behaviour>>",
            (ComponentKind::ActionSelection, _) => "Stamped<Option<Behaviour>>",
            (ComponentKind::Sms, _) => "SmsCycle",
            _ => "?",
        }
    }
}

impl ComponentKind {
    /// The components that read `port` of this component.
    pub fn consumers(self, port: &str) -> Vec<ComponentKind> {
        ComponentKind::ALL
            .into_iter()
            .filter(|c| c.inputs().iter().any(|&(f, p)| f == self && p == port))
            .collect()
    }
}

/// The critical path of one lockstep cycle, in hops: environment → sensory memory → PAM → CSM
/// → attention → GW → PM → AS → SMS → environment.
pub const CRITICAL_PATH_HOPS: u32 = 9;
/// Of those, the hops over Zenoh when frames go over shared memory (the first one, environment
/// → sensory memory, is an iceoryx2 frame).
pub const CRITICAL_PATH_ZENOH_HOPS_WITH_SHM: u32 = CRITICAL_PATH_HOPS - 1;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_input_is_some_components_output() {
        for c in ComponentKind::ALL {
            assert_eq!(ComponentKind::from_name(c.name()), Some(c));
            for (from, port) in c.inputs() {
                assert!(from.outputs().contains(port), "{}/{port}", from.name());
            }
        }
    }
}
