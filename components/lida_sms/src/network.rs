//! The priority network of figure 3: FSMs in priority order, each activated by its trigger bit
//! and kept in control for a number of steps after the trigger drops. The highest active FSM
//! suppresses every FSM below it. An FSM without a trigger is always active (the base layer).

use lida_core::BitSet;

/// Activation state of one layer of the network.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Layer {
    /// Trigger bit; `None`: always active.
    pub trigger: Option<usize>,
    /// Steps it stays active after its trigger drops.
    pub persistence: u32,
    remaining: u32,
    active: bool,
}

impl Layer {
    /// A layer with this trigger and persistence, initially inactive (unless it has no trigger).
    pub fn new(trigger: Option<usize>, persistence: u32) -> Self {
        Self {
            trigger,
            persistence,
            remaining: 0,
            active: trigger.is_none(),
        }
    }

    fn step(&mut self, bits: BitSet) {
        self.active = match self.trigger {
            None => true,
            Some(bit) if bits.get(bit) => {
                self.remaining = self.persistence;
                true
            }
            Some(_) if self.remaining > 0 => {
                self.remaining -= 1;
                true
            }
            Some(_) => false,
        };
    }

    /// Whether the layer wants control this step.
    pub fn active(&self) -> bool {
        self.active
    }
}

/// The FSM layers in priority order (index 0 is the highest).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PriorityNetwork {
    layers: Vec<Layer>,
}

impl PriorityNetwork {
    /// A network over these layers, highest priority first.
    pub fn new(layers: Vec<Layer>) -> Self {
        Self { layers }
    }

    /// Clears persistence counters (a new trial).
    pub fn reset(&mut self) {
        for layer in &mut self.layers {
            *layer = Layer::new(layer.trigger, layer.persistence);
        }
    }

    /// Advances every layer on this step's sensory bits (every layer runs, suppressed or not)
    /// and returns the index of the one in control: the highest active layer.
    pub fn step(&mut self, bits: BitSet) -> Option<usize> {
        for layer in &mut self.layers {
            layer.step(bits);
        }
        self.layers.iter().position(Layer::active)
    }

    /// The layers.
    pub fn layers(&self) -> &[Layer] {
        &self.layers
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const BUMP: usize = 0;
    const STUCK: usize = 1;

    fn bits(bump: bool, stuck: bool) -> BitSet {
        let mut b = BitSet::EMPTY;
        b.set(BUMP, bump);
        b.set(STUCK, stuck);
        b
    }

    fn network() -> PriorityNetwork {
        // unwedger (stuck, 2 steps) > pusher (bump, 3 steps) > finder (always)
        PriorityNetwork::new(vec![
            Layer::new(Some(STUCK), 2),
            Layer::new(Some(BUMP), 3),
            Layer::new(None, 0),
        ])
    }

    #[test]
    fn higher_layers_suppress_lower_ones() {
        let mut n = network();
        assert_eq!(n.step(bits(false, false)), Some(2), "finder by default");
        assert_eq!(
            n.step(bits(true, false)),
            Some(1),
            "pusher suppresses finder"
        );
        assert_eq!(
            n.step(bits(true, true)),
            Some(0),
            "unwedger suppresses pusher"
        );
    }

    #[test]
    fn layers_persist_after_trigger_drops() {
        let mut n = network();
        let seq = [
            (bits(true, false), Some(1)),
            (bits(false, false), Some(1)),
            (bits(false, false), Some(1)),
            (bits(false, false), Some(1)),
            (bits(false, false), Some(2)),
        ];
        for (i, (b, want)) in seq.into_iter().enumerate() {
            assert_eq!(n.step(b), want, "step {i}");
        }
        // The pusher's counter runs while the unwedger suppresses it.
        assert_eq!(n.step(bits(true, true)), Some(0));
        assert_eq!(n.step(bits(false, false)), Some(0));
        assert_eq!(n.step(bits(false, false)), Some(0));
        assert_eq!(
            n.step(bits(false, false)),
            Some(1),
            "pusher's third persistent step"
        );
        assert_eq!(n.step(bits(false, false)), Some(2));
        n.step(bits(true, false));
        n.reset();
        assert_eq!(
            n.step(bits(false, false)),
            Some(2),
            "reset clears persistence"
        );
    }
}
