//! What a component's metrics look like on the bus and in recordings: one
//! [`ComponentSample`] per component per second, JSON.

use crate::histogram::Histogram;
use lida_core::Stamp;
use serde::{Deserialize, Serialize};

/// The port each metered component publishes its samples on: `lida/<run>/<component>/metrics`.
pub const METRICS_PORT: &str = "metrics";

/// The recordings' channel of every component's samples.
pub const METRICS_TOPIC: &str = "/lida/metrics";

/// One component's metrics over the last second (the window) and since its start.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct ComponentSample {
    /// The component instance.
    pub component: String,
    /// The last cycle it processed (a recording logs the sample at its virtual time); `null`
    /// before its first.
    pub stamp: Option<Stamp>,
    /// The sample's number, from 0, per component.
    pub seq: u64,
    /// The component's last sample (its process is stopping).
    pub last: bool,
    /// Seconds of wall time the window covers.
    pub window_s: f64,
    /// Cycles in the window.
    pub cycles: u64,
    /// Cycles since the start.
    pub cycles_total: u64,
    /// Processing time per cycle.
    pub processing: HistogramSample,
    /// Time waiting for inputs per cycle.
    pub wait: HistogramSample,
    /// Inputs late for their cycle, since the start.
    pub late_total: u64,
    /// Inputs dropped, since the start.
    pub dropped_total: u64,
    /// Output messages published, since the start.
    pub published_total: u64,
    /// Messages queued at its inputs after its last cycle.
    pub queue_depth: u64,
    /// Its process.
    pub pid: u32,
    /// Its process's CPU use over the window, in percent of one CPU (`null`: unknown).
    pub cpu_percent: Option<f64>,
    /// Its process's CPU time since it started, in seconds.
    pub cpu_seconds_total: Option<f64>,
    /// Its process's resident memory, in bytes.
    pub rss_bytes: Option<u64>,
}

/// A duration histogram in a sample: the window's quantiles, and the cumulative buckets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct HistogramSample {
    /// Median over the window, in seconds.
    pub p50_s: Option<f64>,
    /// 99th percentile over the window, in seconds.
    pub p99_s: Option<f64>,
    /// Mean over the window, in seconds.
    pub mean_s: Option<f64>,
    /// Every observation since the start (`lida_metrics::histogram::BOUNDS_S` buckets).
    pub total: Histogram,
}

impl HistogramSample {
    /// `now` summed up, its quantiles over what came since `before`.
    pub fn of(now: &Histogram, before: &Histogram) -> Self {
        let window = now.since(before);
        Self {
            p50_s: window.quantile(0.5),
            p99_s: window.quantile(0.99),
            mean_s: window.mean(),
            total: now.clone(),
        }
    }

    /// Observations since the start.
    pub fn count(&self) -> u64 {
        self.total.count
    }
}

impl ComponentSample {
    /// The sample as JSON.
    pub fn to_json(&self) -> Vec<u8> {
        serde_json::to_vec(self).unwrap_or_default()
    }
}
