//! The Current Situational Model and its structure-building codelets: each codelet watches the
//! active nodes and, when its condition holds, builds its node structure (e.g. `object_ahead`
//! over the four front NEAR nodes).

use lida_core::config::PerceptionConfig;
use lida_core::{
    BitLayout, BitSet, CompiledCondition, Component, FeatureNames, InvalidConfig, Percept,
    Situation,
};

/// Highest number of structure-building codelets (structures are a 64-bit set).
pub const MAX_STRUCTURES: usize = 64;

/// The CSM with its codelets.
#[derive(Clone, Debug)]
pub struct CurrentSituationalModel {
    codelets: Vec<CompiledCondition>,
    names: Vec<String>,
    current: Situation,
}

impl CurrentSituationalModel {
    /// Builds the codelets of `config` over the nodes of `layout`.
    pub fn new(config: &PerceptionConfig, layout: &BitLayout) -> Result<Self, InvalidConfig> {
        if config.structures.len() > MAX_STRUCTURES {
            return Err(InvalidConfig::new(
                "perception.structure",
                format!(
                    "{} structures, at most {MAX_STRUCTURES}",
                    config.structures.len()
                ),
            ));
        }
        let nodes_only = FeatureNames {
            nodes: layout,
            structures: &[],
        };
        let mut names = Vec::with_capacity(config.structures.len());
        let mut codelets = Vec::with_capacity(config.structures.len());
        for (i, s) in config.structures.iter().enumerate() {
            let path = format!("perception.structure[{i}]");
            if names.contains(&s.name) || layout.index_of(&s.name).is_some() {
                return Err(InvalidConfig::new(
                    format!("{path}.name"),
                    format!("`{}` is already a node or structure name", s.name),
                ));
            }
            let condition = CompiledCondition::compile(&s.when, nodes_only)
                .map_err(|e| e.at(&format!("{path}.when"), nodes_only))?;
            codelets.push(condition);
            names.push(s.name.clone());
        }
        Ok(Self {
            codelets,
            names,
            current: Situation::default(),
        })
    }

    /// Names of the structures, in bit order.
    pub fn structure_names(&self) -> &[String] {
        &self.names
    }

    /// The situation as last built.
    pub fn current(&self) -> &Situation {
        &self.current
    }
}

impl Component for CurrentSituationalModel {
    type Input<'a> = &'a Percept;
    type Output = Situation;

    fn name(&self) -> &'static str {
        "csm"
    }

    fn start_trial(&mut self, _trial: u32) {
        self.current = Situation::default();
    }

    fn process(&mut self, percept: &Percept) -> Situation {
        let mut structures = BitSet::EMPTY;
        for (i, codelet) in self.codelets.iter().enumerate() {
            structures.set(i, codelet.holds(percept.nodes, BitSet::EMPTY));
        }
        self.current = Situation {
            nodes: percept.nodes,
            structures,
        };
        self.current.clone()
    }
}
