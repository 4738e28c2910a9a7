//! Sensory Memory: the array of boolean bits from the environment's sensors.

use lida_core::{Component, SensorFrame, SensoryData};

/// Sensory Memory keeps the latest frame's bits and passes them on.
#[derive(Clone, Debug, Default)]
pub struct SensoryMemory {
    current: Option<SensoryData>,
}

impl SensoryMemory {
    /// An empty Sensory Memory.
    pub fn new() -> Self {
        Self::default()
    }

    /// The bits it holds now.
    pub fn current(&self) -> Option<&SensoryData> {
        self.current.as_ref()
    }
}

impl Component for SensoryMemory {
    type Input<'a> = &'a SensorFrame;
    type Output = SensoryData;

    fn name(&self) -> &'static str {
        "sensory_memory"
    }

    fn start_trial(&mut self, _trial: u32) {
        self.current = None;
    }

    fn process(&mut self, frame: &SensorFrame) -> SensoryData {
        let data = SensoryData { bits: frame.bits };
        self.current = Some(data.clone());
        data
    }
}
