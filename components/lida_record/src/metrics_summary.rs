//! What `lida inspect` says of a recording's `/lida/metrics` channel: per component, its
//! samples, cycles, processing and input wait over the whole run (from its last sample's
//! cumulative histograms), late and dropped inputs, and its process's peak memory.

use lida_metrics::ComponentSample;
use std::collections::BTreeMap;

/// One component's metrics over a recording.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct MetricsSummary {
    /// The component.
    pub component: String,
    /// Its samples in the recording.
    pub samples: u64,
    /// Cycles it processed (its last sample's count).
    pub cycles: u64,
    /// Median processing time over the run, in seconds.
    pub processing_p50_s: Option<f64>,
    /// 99th percentile of processing time over the run, in seconds.
    pub processing_p99_s: Option<f64>,
    /// Median input wait over the run, in seconds.
    pub wait_p50_s: Option<f64>,
    /// 99th percentile of input wait over the run, in seconds.
    pub wait_p99_s: Option<f64>,
    /// Inputs late for their cycle.
    pub late: u64,
    /// Inputs dropped.
    pub dropped: u64,
    /// Outputs published.
    pub published: u64,
    /// The deepest input queue a sample saw.
    pub max_queue_depth: u64,
    /// Its process's largest resident memory, in bytes.
    pub max_rss_bytes: Option<u64>,
}

/// Collects the samples of a `/lida/metrics` channel, in recording order.
#[derive(Debug, Default)]
pub(crate) struct MetricsCollector {
    last: BTreeMap<String, (ComponentSample, u64, u64, Option<u64>)>,
}

impl MetricsCollector {
    /// One message of the channel (a payload that is not a sample is skipped).
    pub(crate) fn add(&mut self, json: &[u8]) {
        let Ok(sample) = serde_json::from_slice::<ComponentSample>(json) else {
            return;
        };
        let entry = self
            .last
            .entry(sample.component.clone())
            .or_insert_with(|| (sample.clone(), 0, 0, None));
        entry.1 += 1;
        entry.2 = entry.2.max(sample.queue_depth);
        entry.3 = entry.3.max(sample.rss_bytes);
        if sample.cycles_total >= entry.0.cycles_total {
            entry.0 = sample;
        }
    }

    /// A summary per component, by name.
    pub(crate) fn finish(self) -> Vec<MetricsSummary> {
        self.last
            .into_values()
            .map(|(s, samples, queue, rss)| MetricsSummary {
                samples,
                cycles: s.cycles_total,
                processing_p50_s: s.processing.total.quantile(0.5),
                processing_p99_s: s.processing.total.quantile(0.99),
                wait_p50_s: s.wait.total.quantile(0.5),
                wait_p99_s: s.wait.total.quantile(0.99),
                late: s.late_total,
                dropped: s.dropped_total,
                published: s.published_total,
                max_queue_depth: queue,
                max_rss_bytes: rss,
                component: s.component,
            })
            .collect()
    }
}
