//! Reading a recording back: what `lida inspect` prints.

use std::collections::BTreeMap;
use std::path::Path;

/// One channel of a recording.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ChannelReport {
    /// Its topic (the key).
    pub topic: String,
    /// Its schema name.
    pub schema: String,
    /// Messages on it.
    pub messages: u64,
    /// Sequence numbers missing between the first and the last seen.
    pub gaps: u64,
    /// First and last log time (ns of virtual time).
    pub time_range: (u64, u64),
}

/// A whole recording.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Inspection {
    /// Per channel, by topic.
    pub channels: Vec<ChannelReport>,
    /// All messages.
    pub messages: u64,
    /// Metadata records: name → key → value.
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// Whether the file has its summary (a recorder killed before finishing leaves none).
    pub has_summary: bool,
    /// For a file the recorder did not finish: where its whole records end.
    pub cut: Option<crate::readable::Cut>,
    /// Per component, its `/lida/metrics` samples summed up (none recorded: empty).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub metrics: Vec<crate::metrics_summary::MetricsSummary>,
}

/// Reads `path`: every message (with CRC checks), the summary and the metadata. A file that is
/// not MCAP is an error; one the recorder did not finish is read up to its last whole record.
pub fn inspect(path: &Path) -> Result<Inspection, String> {
    let bytes = crate::readable::read(path)?;
    let mut channels: BTreeMap<String, (String, u64, u32, u32, u64, u64)> = BTreeMap::new();
    let mut total = 0;
    let mut metrics = crate::metrics_summary::MetricsCollector::default();
    let stream =
        mcap::MessageStream::new(&bytes).map_err(|e| format!("{}: {e}", path.display()))?;
    for message in stream {
        let Ok(m) = message else { break };
        let schema = m
            .channel
            .schema
            .as_ref()
            .map(|s| s.name.clone())
            .unwrap_or_default();
        let entry = channels.entry(m.channel.topic.clone()).or_insert((
            schema,
            0,
            u32::MAX,
            0,
            u64::MAX,
            0,
        ));
        entry.1 += 1;
        entry.2 = entry.2.min(m.sequence);
        entry.3 = entry.3.max(m.sequence);
        entry.4 = entry.4.min(m.log_time);
        entry.5 = entry.5.max(m.log_time);
        total += 1;
        if m.channel.topic == lida_metrics::METRICS_TOPIC {
            metrics.add(&m.data);
        }
    }
    let summary = mcap::Summary::read(&bytes).ok().flatten();
    let cut = crate::readable::cut(&bytes);
    let mut metadata = BTreeMap::new();
    if let Some(summary) = &summary {
        for index in &summary.metadata_indexes {
            if let Ok(m) = mcap::read::metadata(&bytes, index) {
                metadata.insert(m.name, m.metadata);
            }
        }
    } else if let Some(cut) = &cut {
        metadata = crate::readable::metadata(&bytes, cut);
    }
    Ok(Inspection {
        channels: channels
            .into_iter()
            .map(|(topic, (schema, n, lo, hi, t0, t1))| ChannelReport {
                topic,
                schema,
                messages: n,
                gaps: u64::from(hi - lo + 1).saturating_sub(n),
                time_range: (t0, t1),
            })
            .collect(),
        messages: total,
        metadata,
        has_summary: summary.is_some(),
        cut: cut.filter(|_| summary.is_none()),
        metrics: metrics.finish(),
    })
}
