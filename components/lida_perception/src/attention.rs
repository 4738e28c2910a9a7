//! The attention codelet concerned with the entire current situation: it brings the whole
//! CSM content to the Global Workspace as one coalition.

use lida_core::config::AttentionConfig;
use lida_core::{Coalition, Component, InvalidConfig, Situation, Stamp};

/// Name of the codelet, carried by its coalitions.
pub const CODELET: &str = "whole_situation";

/// The whole-situation attention codelet.
#[derive(Clone, Debug)]
pub struct AttentionCodelet {
    base_activation: f64,
    structure_bonus: f64,
}

impl AttentionCodelet {
    /// Builds the codelet.
    pub fn new(config: &AttentionConfig) -> Result<Self, InvalidConfig> {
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
        Ok(Self {
            base_activation: config.base_activation,
            structure_bonus: config.structure_bonus,
        })
    }
}

impl Component for AttentionCodelet {
    type Input<'a> = (&'a Stamp, &'a Situation);
    type Output = Coalition;

    fn name(&self) -> &'static str {
        "attention"
    }

    fn process(&mut self, (stamp, situation): (&Stamp, &Situation)) -> Coalition {
        Coalition {
            stamp: stamp.clone(),
            codelet: CODELET.to_owned(),
            content: situation.clone(),
            activation: self.base_activation
                + self.structure_bonus * f64::from(situation.structures.count()),
        }
    }
}
