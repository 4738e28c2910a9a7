//! Feature detectors and Perceptual Associative Memory: one feature detector per sensory bit
//! activates the PAM node of the same name (`front_l1.near`, `bump`, `stuck`, ...). A node takes
//! part in the percept when its activation reaches the perception threshold.

use lida_core::config::PerceptionConfig;
use lida_core::{BitSet, Component, InvalidConfig, Percept, SensoryData};

/// Feature detectors plus PAM.
#[derive(Clone, Debug)]
pub struct Pam {
    node_count: usize,
    node_activation: f64,
    threshold: f64,
    activations: Vec<f64>,
}

impl Pam {
    /// PAM with one node per bit of a layout of `node_count` bits.
    pub fn new(config: &PerceptionConfig, node_count: usize) -> Result<Self, InvalidConfig> {
        if !(0.0..=1.0).contains(&config.node_activation) {
            return Err(InvalidConfig::new(
                "perception.node_activation",
                format!("must lie in [0, 1], got {}", config.node_activation),
            ));
        }
        if !config.perception_threshold.is_finite() {
            return Err(InvalidConfig::new(
                "perception.perception_threshold",
                "must be finite",
            ));
        }
        Ok(Self {
            node_count,
            node_activation: config.node_activation,
            threshold: config.perception_threshold,
            activations: vec![0.0; node_count],
        })
    }

    /// Current node activations, in bit order.
    pub fn activations(&self) -> &[f64] {
        &self.activations
    }
}

impl Component for Pam {
    type Input<'a> = &'a SensoryData;
    type Output = Percept;

    fn name(&self) -> &'static str {
        "pam"
    }

    fn process(&mut self, data: &SensoryData) -> Percept {
        let mut nodes = BitSet::EMPTY;
        for (i, activation) in self
            .activations
            .iter_mut()
            .enumerate()
            .take(self.node_count)
        {
            // Feature detector i: its bit drives node i.
            *activation = if data.bits.get(i) {
                self.node_activation
            } else {
                0.0
            };
            nodes.set(i, *activation > 0.0 && *activation >= self.threshold);
        }
        Percept { nodes }
    }
}
