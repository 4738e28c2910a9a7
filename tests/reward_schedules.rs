//! Each FSM's reward schedule of the paper's section 2.3, as declared in agent_configs/base.toml,
//! evaluated on the percepts that follow a command (structures built by the real CSM).

mod common;

use lida_config::{AgentModules, layout_of};
use lida_core::{BitSet, Component, Percept};

struct Fixture {
    modules: AgentModules,
    layout: lida_core::BitLayout,
    commands: Vec<String>,
}

impl Fixture {
    fn new() -> Self {
        let world = common::paper_world();
        let modules = AgentModules::build(&common::condition("dynamic"), &world, 0).unwrap();
        let commands = world
            .robot
            .commands
            .iter()
            .map(|c| c.name.clone())
            .collect();
        Self {
            modules,
            layout: layout_of(&world),
            commands,
        }
    }

    /// The reward `fsm` gets for `command` followed by percepts with `bits` on.
    fn reward(&mut self, fsm: &str, command: &str, bits: &[&str]) -> f64 {
        let mut nodes = BitSet::EMPTY;
        for b in bits {
            nodes.set(self.layout.index_of(b).unwrap(), true);
        }
        let situation = self.modules.csm.process(&Percept { nodes });
        let sms = &self.modules.sms;
        let fsm = &sms.fsms()[sms.fsm_index(fsm).unwrap()];
        let command = self.commands.iter().position(|c| c == command).unwrap();
        fsm.schedule
            .reward(command, situation.nodes, situation.structures)
    }
}

#[test]
fn finder_rewards_forward_into_a_near_object() {
    let mut f = Fixture::new();
    assert_eq!(f.reward("finder", "forward", &["front_l1.near"]), 3.0);
    assert_eq!(
        f.reward("finder", "forward", &["front_r2.near", "bump"]),
        3.0
    );
    assert_eq!(
        f.reward("finder", "forward", &["front_l1.far"]),
        -1.0,
        "FAR is not NEAR"
    );
    assert_eq!(
        f.reward("finder", "forward", &["left_front.near"]),
        -1.0,
        "a side object is not in front"
    );
    assert_eq!(f.reward("finder", "forward", &[]), -1.0);
    assert_eq!(f.reward("finder", "left_13", &["front_l1.near"]), 0.0);
    assert_eq!(f.reward("finder", "right_22", &[]), 0.0);
}

#[test]
fn pusher_rewards_forward_while_touching() {
    let mut f = Fixture::new();
    assert_eq!(f.reward("pusher", "forward", &["bump"]), 1.0);
    assert_eq!(
        f.reward("pusher", "forward", &["bump", "front_l1.near"]),
        1.0
    );
    assert_eq!(
        f.reward("pusher", "forward", &["front_l1.near"]),
        -3.0,
        "near but not touching"
    );
    assert_eq!(f.reward("pusher", "forward", &[]), -3.0);
    assert_eq!(f.reward("pusher", "left_22", &["bump"]), 0.0);
}

#[test]
fn unwedger_punishes_forward_while_wedged() {
    let mut f = Fixture::new();
    assert_eq!(f.reward("unwedger", "forward", &["stuck"]), -3.0);
    assert_eq!(f.reward("unwedger", "forward", &["stuck", "bump"]), -3.0);
    assert_eq!(f.reward("unwedger", "forward", &[]), 1.0);
    assert_eq!(f.reward("unwedger", "forward", &["bump"]), 1.0);
    assert_eq!(f.reward("unwedger", "right_13", &["stuck"]), 0.0);
    assert_eq!(f.reward("unwedger", "left_13", &[]), 0.0);
}
