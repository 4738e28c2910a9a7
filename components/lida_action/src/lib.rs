//! The action-selection phase of the LIDA cycle, before the SMS: Procedural Memory recruits
//! the schemes whose context matches the conscious broadcast and instantiates their behaviours;
//! Action Selection picks the most active behaviour above its threshold and sends it to the SMS.

use lida_core::config::{ActionSelectionConfig, ProceduralMemoryConfig};
use lida_core::{
    Behaviour, BitLayout, Broadcast, CompiledCondition, Component, FeatureNames, InvalidConfig,
};

/// A compiled scheme.
#[derive(Clone, Debug)]
struct Scheme {
    context: CompiledCondition,
    behaviour: String,
    activation: f64,
}

/// Procedural Memory.
#[derive(Clone, Debug)]
pub struct ProceduralMemory {
    schemes: Vec<Scheme>,
}

impl ProceduralMemory {
    /// Builds the schemes; contexts may name nodes of `layout` and the agent's `structures`.
    pub fn new(
        config: &ProceduralMemoryConfig,
        layout: &BitLayout,
        structures: &[String],
    ) -> Result<Self, InvalidConfig> {
        if config.schemes.is_empty() {
            return Err(InvalidConfig::new(
                "procedural_memory.scheme",
                "Procedural Memory needs at least one scheme",
            ));
        }
        let names = FeatureNames {
            nodes: layout,
            structures,
        };
        let mut schemes = Vec::with_capacity(config.schemes.len());
        for (i, s) in config.schemes.iter().enumerate() {
            let path = format!("procedural_memory.scheme[{i}]");
            let context = CompiledCondition::compile(&s.context, names)
                .map_err(|e| e.at(&format!("{path}.context"), names))?;
            if !s.base_activation.is_finite() {
                return Err(InvalidConfig::new(
                    format!("{path}.base_activation"),
                    "must be finite",
                ));
            }
            schemes.push(Scheme {
                context,
                behaviour: s.behaviour.clone(),
                activation: s.base_activation,
            });
        }
        Ok(Self { schemes })
    }

    /// The behaviours the schemes instantiate.
    pub fn behaviours(&self) -> impl Iterator<Item = &str> {
        self.schemes.iter().map(|s| s.behaviour.as_str())
    }
}

impl Component for ProceduralMemory {
    type Input<'a> = &'a Broadcast;
    type Output = Vec<Behaviour>;

    fn name(&self) -> &'static str {
        "procedural_memory"
    }

    fn process(&mut self, broadcast: &Broadcast) -> Vec<Behaviour> {
        let content = &broadcast.content;
        self.schemes
            .iter()
            .filter(|s| s.context.holds(content.nodes, content.structures))
            .map(|s| Behaviour {
                name: s.behaviour.clone(),
                activation: s.activation,
            })
            .collect()
    }
}

/// Action Selection.
#[derive(Clone, Debug)]
pub struct ActionSelection {
    threshold: f64,
}

impl ActionSelection {
    /// Builds Action Selection.
    pub fn new(config: &ActionSelectionConfig) -> Result<Self, InvalidConfig> {
        if !config.selection_threshold.is_finite() {
            return Err(InvalidConfig::new(
                "action_selection.selection_threshold",
                "must be finite",
            ));
        }
        Ok(Self {
            threshold: config.selection_threshold,
        })
    }
}

impl Component for ActionSelection {
    type Input<'a> = &'a [Behaviour];
    type Output = Option<Behaviour>;

    fn name(&self) -> &'static str {
        "action_selection"
    }

    fn process(&mut self, candidates: &[Behaviour]) -> Option<Behaviour> {
        candidates
            .iter()
            .filter(|b| b.activation >= self.threshold)
            .fold(None::<&Behaviour>, |best, b| match best {
                Some(x) if x.activation >= b.activation => Some(x),
                _ => Some(b),
            })
            .cloned()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lida_core::Situation;
    use lida_core::config::{Condition, SchemeConfig};

    #[test]
    fn schemes_match_context_and_selection_takes_the_most_active() {
        let layout = BitLayout::from_sensor_names(&["a"]);
        let structures = vec!["ahead".to_string()];
        let scheme = |name: &str, any: &[&str], activation| SchemeConfig {
            name: name.into(),
            context: Condition {
                any: any.iter().map(|s| s.to_string()).collect(),
                ..Condition::default()
            },
            behaviour: name.into(),
            base_activation: activation,
        };
        let config = ProceduralMemoryConfig {
            schemes: vec![scheme("wander", &[], 0.4), scheme("push", &["ahead"], 0.9)],
        };
        let mut pm = ProceduralMemory::new(&config, &layout, &structures).unwrap();
        let mut broadcast = Broadcast {
            codelet: "c".into(),
            content: Situation::default(),
            activation: 1.0,
        };
        let names = |v: &[Behaviour]| v.iter().map(|b| b.name.clone()).collect::<Vec<_>>();
        assert_eq!(names(&pm.process(&broadcast)), ["wander"]);
        broadcast.content.structures.set(0, true);
        let candidates = pm.process(&broadcast);
        assert_eq!(names(&candidates), ["wander", "push"]);
        let mut selection = ActionSelection::new(&ActionSelectionConfig {
            selection_threshold: 0.5,
        })
        .unwrap();
        assert_eq!(selection.process(&candidates).unwrap().name, "push");
        assert!(
            selection.process(&candidates[..1]).is_none(),
            "below threshold"
        );
        let bad = ProceduralMemoryConfig {
            schemes: vec![scheme("x", &["nope"], 1.0)],
        };
        let err = ProceduralMemory::new(&bad, &layout, &structures).unwrap_err();
        assert_eq!(err.path, "procedural_memory.scheme[0].context.any[0]");
    }
}
