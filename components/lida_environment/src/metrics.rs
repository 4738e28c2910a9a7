//! Box-pushing metrics of one trial: how far the boxes travelled and how far they ended up
//! from where they started, and (in a world with regimes) which regime held when.

use rapier2d::prelude::Vector;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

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
    /// `box_distance_m` per box, by the box's name.
    #[serde(default)]
    pub box_distance_by_name_m: BTreeMap<String, f64>,
    /// Steps applied since the reset.
    pub steps: u32,
    /// In a world with `[[regime]]`s: which regime held from which step on (the first from
    /// step 0; each until the next one's `from_step`, or through the trial's closing cycle).
    /// Empty, and not written, in a world without regimes.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub regimes: Vec<RegimeSpan>,
    /// In a world with `[[event]]`s: the events that took effect in this trial, in words
    /// (`trial 3 step 0: box.*.mass = 1000`). Empty, and not written, otherwise.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub events: Vec<String>,
}

/// A stretch of a trial under one regime.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct RegimeSpan {
    /// The first step (from 0) of the stretch.
    pub from_step: u32,
    /// The regime in force: `base`, a regime's name, or several joined by `+`.
    pub regime: String,
}

/// Accumulates [`TrialMetrics`] step by step without allocating.
pub(crate) struct MetricsTracker {
    /// Box names, in config order.
    names: Vec<String>,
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
    /// Starts a trial with the boxes `names` at `start`.
    pub fn new(names: Vec<String>, start: Vec<Vector>) -> Self {
        let n = start.len();
        MetricsTracker {
            names,
            before: start.clone(),
            start,
            metrics: TrialMetrics {
                per_box_distance_m: vec![0.0; n],
                ..TrialMetrics::default()
            },
        }
    }

    /// Steps applied since the trial started.
    pub fn steps(&self) -> u32 {
        self.metrics.steps
    }

    /// The regime in force from `step` on (recorded only when it differs from the last).
    pub fn regime(&mut self, step: u32, regime: String) {
        let spans = &mut self.metrics.regimes;
        if spans.last().is_none_or(|last| last.regime != regime) {
            spans.push(RegimeSpan {
                from_step: step,
                regime,
            });
        }
    }

    /// An event took effect at this trial's current step.
    pub fn event(&mut self, words: &str) {
        self.metrics.events.push(words.to_owned());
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
        metrics.box_distance_by_name_m = self
            .names
            .iter()
            .cloned()
            .zip(metrics.per_box_distance_m.iter().copied())
            .collect();
        metrics
    }
}
