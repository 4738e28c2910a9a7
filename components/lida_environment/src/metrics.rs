//! Box-pushing metrics of one trial: how far the boxes travelled and how far they ended up
//! from where they started.

use rapier2d::prelude::Vector;
use serde::{Deserialize, Serialize};

/// What a trial did to the boxes, since the last reset.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct TrialMetrics {
    /// Sum over steps and boxes of how far each box's centre moved during the step (metres):
    /// the distance the boxes were pushed, the quantity of the paper's Table 1.
    pub box_distance_m: f64,
    /// Sum over boxes of the straight-line distance from the box's centre at reset to its
    /// centre now (metres).
    pub box_displacement_m: f64,
    /// `box_distance_m` per box, in config order.
    pub per_box_distance_m: Vec<f64>,
    /// Steps applied since the reset.
    pub steps: u32,
}

/// Accumulates [`TrialMetrics`] step by step without allocating.
pub(crate) struct MetricsTracker {
    /// Box centres at reset.
    start: Vec<Vector>,
    /// Box centres before the step being applied (scratch buffer).
    before: Vec<Vector>,
    metrics: TrialMetrics,
}

fn distance(a: Vector, b: Vector) -> f64 {
    (f64::from(a.x) - f64::from(b.x)).hypot(f64::from(a.y) - f64::from(b.y))
}

impl MetricsTracker {
    /// Starts a trial with the boxes at `start`.
    pub fn new(start: Vec<Vector>) -> Self {
        let n = start.len();
        MetricsTracker {
            before: start.clone(),
            start,
            metrics: TrialMetrics {
                per_box_distance_m: vec![0.0; n],
                ..TrialMetrics::default()
            },
        }
    }

    /// Records the box centres before a step.
    pub fn begin_step(&mut self, centres: impl Iterator<Item = Vector>) {
        self.before.clear();
        self.before.extend(centres);
    }

    /// Adds the step that moved the boxes from the recorded centres to `centres`.
    pub fn end_step(&mut self, centres: impl Iterator<Item = Vector>) {
        for ((now, before), total) in centres
            .zip(&self.before)
            .zip(&mut self.metrics.per_box_distance_m)
        {
            let d = distance(now, *before);
            *total += d;
            self.metrics.box_distance_m += d;
        }
        self.metrics.steps += 1;
    }

    /// The metrics so far, with the displacement of the boxes now at `centres`.
    pub fn snapshot(&self, centres: impl Iterator<Item = Vector>) -> TrialMetrics {
        let mut metrics = self.metrics.clone();
        metrics.box_displacement_m = centres
            .zip(&self.start)
            .map(|(now, start)| distance(now, *start))
            .sum();
        metrics
    }
}
