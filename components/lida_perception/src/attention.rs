//! An attention codelet: it watches the CSM's situation and, when the structures it
//! requires are all present (the paper's codelet requires none: it is concerned with the
//! entire current situation), brings a coalition to the Global Workspace: the whole situation,
//! or only what it attends to. With nothing to say it brings none (a `null` coalition).

use lida_core::config::{AttentionConfig, AttentionContent};
use lida_core::{BitSet, Coalition, Component, InvalidConfig, Situation};

/// Name of the paper's codelet, when it is built without an instance name.
pub const CODELET: &str = "whole_situation";

/// An attention codelet.
#[derive(Clone, Debug)]
pub struct AttentionCodelet {
    name: String,
    base_activation: f64,
    structure_bonus: f64,
    requires: BitSet,
    content: AttentionContent,
}

impl AttentionCodelet {
    /// Builds the paper's whole-situation codelet (a config that requires nothing).
    pub fn new(config: &AttentionConfig) -> Result<Self, InvalidConfig> {
        Self::named(CODELET, config, &[])
    }

    /// Builds the codelet `name` (the name its coalitions carry) over the CSM's `structures`.
    pub fn named(
        name: &str,
        config: &AttentionConfig,
        structures: &[String],
    ) -> Result<Self, InvalidConfig> {
        for (field, v) in [
            ("base_activation", config.base_activation),
            ("structure_bonus", config.structure_bonus),
        ] {
            if !v.is_finite() || v < 0.0 {
                return Err(InvalidConfig::new(
                    format!("attention.{field}"),
                    format!("must be finite and ≥ 0, got {v}"),
                ));
            }
        }
        let mut requires = BitSet::EMPTY;
        for (j, structure) in config.requires.iter().enumerate() {
            let Some(index) = structures.iter().position(|s| s == structure) else {
                return Err(InvalidConfig::unknown(
                    format!("attention.requires[{j}]"),
                    "structure",
                    structure,
                    structures.iter().map(String::as_str),
                ));
            };
            requires.set(index, true);
        }
        Ok(Self {
            name: name.to_owned(),
            base_activation: config.base_activation,
            structure_bonus: config.structure_bonus,
            requires,
            content: config.content,
        })
    }

    /// The name its coalitions carry.
    pub fn name(&self) -> &str {
        &self.name
    }
}

impl Component for AttentionCodelet {
    type Input<'a> = &'a Situation;
    type Output = Option<Coalition>;

    fn name(&self) -> &'static str {
        "attention"
    }

    fn process(&mut self, situation: &Situation) -> Option<Coalition> {
        if situation.structures.0 & self.requires.0 != self.requires.0 {
            return None;
        }
        let content = match self.content {
            AttentionContent::Whole => situation.clone(),
            AttentionContent::Attended => Situation {
                nodes: situation.nodes,
                structures: BitSet(situation.structures.0 & self.requires.0),
            },
        };
        let activation =
            self.base_activation + self.structure_bonus * f64::from(content.structures.count());
        Some(Coalition {
            codelet: self.name.clone(),
            content,
            activation,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config(requires: &[&str], content: AttentionContent) -> AttentionConfig {
        AttentionConfig {
            base_activation: 1.0,
            structure_bonus: 0.5,
            requires: requires.iter().map(|s| s.to_string()).collect(),
            content,
        }
    }

    #[test]
    fn a_focused_codelet_speaks_only_when_its_structures_are_there() {
        let structures = ["ahead".to_owned(), "wedged".to_owned()];
        let mut whole =
            AttentionCodelet::named("w", &config(&[], AttentionContent::Whole), &structures)
                .unwrap();
        let focused = config(&["wedged"], AttentionContent::Attended);
        let mut focused = AttentionCodelet::named("f", &focused, &structures).unwrap();
        let mut situation = Situation::default();
        situation.structures.set(0, true);
        assert!(
            focused.process(&situation).is_none(),
            "not wedged: nothing to say"
        );
        let w = whole.process(&situation).unwrap();
        assert_eq!((w.codelet.as_str(), w.activation), ("w", 1.5));
        situation.structures.set(1, true);
        let f = focused.process(&situation).unwrap();
        assert_eq!(f.codelet, "f");
        assert_eq!(
            f.content.structures,
            BitSet(0b10),
            "only what it attends to"
        );
        assert_eq!(f.activation, 1.5);
        assert_eq!(whole.process(&situation).unwrap().activation, 2.0);
        let unknown = config(&["nowhere"], AttentionContent::Whole);
        let e = AttentionCodelet::named("x", &unknown, &structures).unwrap_err();
        assert_eq!(e.path, "attention.requires[0]");
    }
}
