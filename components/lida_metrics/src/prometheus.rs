//! Samples in the Prometheus text exposition format (version 0.0.4): counters end in
//! `_total`, durations are histograms in seconds, one label, `component="..."`.

use crate::sample::{ComponentSample, HistogramSample};
use std::fmt::Write;

/// The `Content-Type` of the text format.
pub const CONTENT_TYPE: &str = "text/plain; version=0.0.4; charset=utf-8";

/// A family's value in a sample (`None`: no series for it).
type Value = fn(&ComponentSample) -> Option<f64>;

/// Every sample's series, one metric family after another.
pub fn render(samples: &[ComponentSample]) -> String {
    let mut out = String::with_capacity(4096 + samples.len() * 8192);
    let counters: [(&str, &str, Value); 4] = [
        ("lida_cycles_total", "Cycles a component processed.", |s| {
            Some(s.cycles_total as f64)
        }),
        (
            "lida_inputs_late_total",
            "Inputs that came too late for their cycle (free-run: superseded).",
            |s| Some(s.late_total as f64),
        ),
        (
            "lida_inputs_dropped_total",
            "Inputs dropped: undecodable, another run's, or out of step.",
            |s| Some(s.dropped_total as f64),
        ),
        (
            "lida_outputs_published_total",
            "Output messages a component published.",
            |s| Some(s.published_total as f64),
        ),
    ];
    for (name, help, value) in counters {
        family(&mut out, name, help, "counter", samples, value);
    }
    histogram(
        &mut out,
        "lida_processing_seconds",
        "Processing time of a component's cycle.",
        samples,
        |s| &s.processing,
    );
    histogram(
        &mut out,
        "lida_input_wait_seconds",
        "Time a component waited for its inputs, from its previous cycle's end.",
        samples,
        |s| &s.wait,
    );
    family(
        &mut out,
        "lida_queue_depth",
        "Messages queued at a component's inputs after its last cycle.",
        "gauge",
        samples,
        |s| Some(s.queue_depth as f64),
    );
    family(
        &mut out,
        "lida_process_cpu_seconds_total",
        "CPU time of the component's process (shared by the components placed in it).",
        "counter",
        samples,
        |s| s.cpu_seconds_total,
    );
    family(
        &mut out,
        "lida_process_resident_memory_bytes",
        "Resident memory of the component's process (shared by the components placed in it).",
        "gauge",
        samples,
        |s| s.rss_bytes.map(|b| b as f64),
    );
    out
}

fn family(
    out: &mut String,
    name: &str,
    help: &str,
    kind: &str,
    samples: &[ComponentSample],
    value: Value,
) {
    let _ = writeln!(out, "# HELP {name} {help}\n# TYPE {name} {kind}");
    for sample in samples {
        if let Some(v) = value(sample) {
            let _ = writeln!(
                out,
                "{name}{{component=\"{}\"}} {}",
                escape(&sample.component),
                number(v)
            );
        }
    }
}

fn histogram(
    out: &mut String,
    name: &str,
    help: &str,
    samples: &[ComponentSample],
    of: fn(&ComponentSample) -> &HistogramSample,
) {
    let _ = writeln!(out, "# HELP {name} {help}\n# TYPE {name} histogram");
    for sample in samples {
        let component = escape(&sample.component);
        let total = &of(sample).total;
        for (bound, count) in total.cumulative() {
            let le = if bound.is_infinite() {
                "+Inf".to_owned()
            } else {
                number(bound)
            };
            let _ = writeln!(
                out,
                "{name}_bucket{{component=\"{component}\",le=\"{le}\"}} {count}"
            );
        }
        let _ = writeln!(
            out,
            "{name}_sum{{component=\"{component}\"}} {}",
            number(total.sum_s)
        );
        let _ = writeln!(
            out,
            "{name}_count{{component=\"{component}\"}} {}",
            total.count
        );
    }
}

/// A label value with `\`, `"` and newlines escaped.
fn escape(value: &str) -> String {
    value
        .replace('\\', "\\\\")
        .replace('"', "\\\"")
        .replace('\n', "\\n")
}

/// A sample value as Go's `strconv` would read it.
fn number(v: f64) -> String {
    if v.is_nan() {
        "NaN".to_owned()
    } else if v.is_infinite() {
        if v > 0.0 { "+Inf" } else { "-Inf" }.to_owned()
    } else {
        format!("{v}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::meter::{Cycle, Registry, Sampler};
    use lida_core::{RunId, Stamp};

    #[test]
    fn every_family_has_its_type_and_one_series_per_component() {
        let registry = Registry::default();
        for name in ["pam", "a\"b"] {
            let meter = registry.meter("r", name);
            let stamp = Stamp {
                run_id: RunId::new("r"),
                trial: 0,
                step: 0,
                virtual_ns: 0,
                closing: false,
            };
            for _ in 0..2 {
                let started = meter.start();
                let cycle = Cycle {
                    stamp: &stamp,
                    published: 1,
                    queue_depth: 0,
                    late_total: 0,
                    dropped_total: 0,
                };
                meter.end(started, cycle);
            }
        }
        let text = render(&Sampler::new().sample(&registry, "r", false));
        assert!(text.contains("# TYPE lida_cycles_total counter\n"));
        assert!(text.contains("lida_cycles_total{component=\"pam\"} 2\n"));
        assert!(
            text.contains("lida_cycles_total{component=\"a\\\"b\"} 2\n"),
            "escaped"
        );
        assert!(text.contains("# TYPE lida_processing_seconds histogram\n"));
        assert!(text.contains("lida_processing_seconds_bucket{component=\"pam\",le=\"+Inf\"} 2\n"));
        assert!(text.contains("lida_processing_seconds_count{component=\"pam\"} 2\n"));
        assert!(text.contains("lida_input_wait_seconds_count{component=\"pam\"} 1\n"));
        assert!(text.contains("lida_outputs_published_total{component=\"pam\"} 2\n"));
        assert!(text.contains("lida_process_resident_memory_bytes{component=\"pam\"} "));
        for line in text.lines().filter(|l| !l.starts_with('#')) {
            let (series, value) = line.rsplit_once(' ').unwrap();
            assert!(series.contains("component=\""), "{line}");
            assert!(value == "+Inf" || value.parse::<f64>().is_ok(), "{line}");
        }
    }
}
