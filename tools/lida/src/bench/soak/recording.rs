//! The soak's recording read back, streamed through the `mcap` crate's own reader (the file of
//! a long soak holds gigabytes): for every output port of the graph, how many messages each
//! cycle (trial, step) of the protocol has. Complete means one each, for every cycle.

use anyhow::{Context, Result};
use lida_node::launcher::LaunchOptions;
use mcap::records::Record;
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader};
use std::collections::BTreeMap;
use std::io::Read;
use std::path::Path;

/// One channel's tally.
pub struct Channel {
    /// Messages on it.
    messages: u64,
    /// Per cycle, how many messages had its stamp (saturating at 255).
    per_cycle: Vec<u8>,
    /// Messages whose stamp lies outside the protocol, or that have none.
    strays: u64,
}

/// The recording's channels of the graph's ports, by topic.
pub struct Completeness {
    cycles: usize,
    channels: BTreeMap<String, Channel>,
    other_messages: u64,
}

#[derive(serde::Deserialize)]
struct Head {
    stamp: Option<StampHead>,
}

#[derive(serde::Deserialize)]
struct StampHead {
    trial: u32,
    step: u32,
}

/// Reads `file`, the recording of the run `options` launched.
pub fn completeness(file: &Path, options: &LaunchOptions) -> Result<Completeness> {
    let run = options.protocol.run_id.as_str();
    let (trials, steps) = (options.protocol.trials, options.protocol.steps);
    let cycles = trials as usize * (steps as usize + 1);
    let mut channels: BTreeMap<String, Channel> = BTreeMap::new();
    for instance in &options.graph.instances {
        for output in &instance.outputs {
            let topic = format!("lida/{run}/{}/{}", instance.name, output.port);
            let tally = Channel {
                messages: 0,
                per_cycle: vec![0; cycles],
                strays: 0,
            };
            channels.insert(topic, tally);
        }
    }
    let mut ids: BTreeMap<u16, String> = BTreeMap::new();
    let mut other_messages = 0;
    let mut visit = |record: Record<'_>| match record {
        Record::Channel(c) => {
            ids.insert(c.id, c.topic);
        }
        Record::Message { header, data } => {
            let tally = ids
                .get(&header.channel_id)
                .and_then(|t| channels.get_mut(t));
            let Some(tally) = tally else {
                other_messages += 1;
                return;
            };
            tally.messages += 1;
            let cycle = serde_json::from_slice::<Head>(&data)
                .ok()
                .and_then(|h| h.stamp)
                .filter(|s| s.trial < trials && s.step <= steps)
                .map(|s| s.trial as usize * (steps as usize + 1) + s.step as usize);
            match cycle {
                Some(k) => tally.per_cycle[k] = tally.per_cycle[k].saturating_add(1),
                None => tally.strays += 1,
            }
        }
        _ => {}
    };
    stream(file, &mut visit).with_context(|| format!("reading {}", file.display()))?;
    Ok(Completeness {
        cycles,
        channels,
        other_messages,
    })
}

/// Feeds every record of `file` (chunks opened) to `visit`.
fn stream(file: &Path, visit: &mut dyn FnMut(Record<'_>)) -> Result<()> {
    let mut reader = LinearReader::new();
    let mut input = std::fs::File::open(file)?;
    while let Some(event) = reader.next_event() {
        match event? {
            LinearReadEvent::ReadRequest(n) => {
                let read = input.read(reader.insert(n.max(1 << 16)))?;
                reader.notify_read(read);
            }
            LinearReadEvent::Record { data, opcode } => visit(mcap::parse_record(opcode, data)?),
        }
    }
    Ok(())
}

impl Completeness {
    /// Every channel of the graph's ports holds every cycle once and nothing else.
    pub fn is_complete(&self) -> bool {
        self.channels
            .values()
            .all(|c| c.strays == 0 && c.per_cycle.iter().all(|&n| n == 1))
    }

    /// Prints each channel's messages, cycles missing and cycles held more than once.
    pub fn print(&self) {
        println!(
            "soak: recording, {} cycles expected on each of {} ports ({} messages on other channels):",
            self.cycles,
            self.channels.len(),
            self.other_messages
        );
        for (topic, c) in &self.channels {
            let missing = c.per_cycle.iter().filter(|&&n| n == 0).count();
            let repeated = c.per_cycle.iter().filter(|&&n| n > 1).count();
            let port = topic.splitn(3, '/').nth(2).unwrap_or(topic);
            println!(
                "soak:   {port:<28} {:>9} messages, {missing} cycles missing, {repeated} held more than once, {} strays",
                c.messages, c.strays
            );
        }
        println!(
            "soak: recording {}",
            if self.is_complete() {
                "complete: every cycle once on every port"
            } else {
                "INCOMPLETE"
            }
        );
    }
}
