//! The MCAP writer of a run.

use crate::hold::{Held, TrialHold};
use crate::route::{Route, Routes};
use crate::view::{Drawer, ViewChannel};
use lida_core::{MotorCommand, RewardEvent, SensorFrame, Stamp, Stamped, SubstepFrame};
use lida_graph::{Graph, ports};
use lida_runtime::{CycleMessages, Observer, TrialReport};
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// What a recording says about its run (the metadata record `lida.run`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunInfo {
    /// The run id.
    pub run_id: String,
    /// The seed.
    pub seed: u64,
    /// The agent config as used (merged over its bases), as TOML.
    pub agent_config: String,
    /// The world config, as TOML.
    pub world_config: String,
    /// The git revision of the code that ran (empty if unknown).
    pub git_revision: String,
    /// Which placement recorded it (`in-process`, `distributed`).
    pub placement: String,
    /// The run's component graph (`None`: the paper's, built in): its instance names make
    /// the keys, and the types of its ports the channels' schemas.
    pub graph: Option<Arc<Graph>>,
}

/// A recording could not be written.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The file could not be created.
    #[error("cannot create {path}: {source}")]
    Create {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// MCAP refused a record.
    #[error("writing {path}: {reason}")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// What mcap said.
        reason: String,
    },
}

/// The virtual time of a message's stamp (`{"stamp": {"virtual_ns": ..}, ..}`), read without
/// building the message: every other field is skipped unparsed. `None` for messages without
/// a stamp (stats, reports) or that are not JSON.
pub(crate) fn stamp_time(json: &[u8]) -> Option<u64> {
    #[derive(serde::Deserialize)]
    struct VirtualTime {
        virtual_ns: u64,
    }
    #[derive(serde::Deserialize)]
    struct Stamped {
        stamp: Option<VirtualTime>,
    }
    serde_json::from_slice::<Stamped>(json)
        .ok()?
        .stamp
        .map(|t| t.virtual_ns)
}

/// The JSON of the distributed environment's `environment/trial` (`TrialEnd`) for an
/// in-process trial that ended at the cycle `stamp`.
pub(crate) fn trial_end_json(
    stamp: &lida_core::Stamp,
    metrics: &lida_environment::TrialMetrics,
) -> Vec<u8> {
    #[derive(serde::Serialize)]
    struct TrialEnd<'a> {
        stamp: &'a lida_core::Stamp,
        metrics: &'a lida_environment::TrialMetrics,
    }
    serde_json::to_vec(&TrialEnd { stamp, metrics }).unwrap_or_default()
}

/// Chunks are flushed at this size, so that little is lost if the recorder is killed.
const CHUNK_SIZE: u64 = 256 * 1024;

struct Channel {
    id: u16,
    sequence: u32,
}

/// Writes one run to an MCAP file.
pub struct Recorder {
    path: PathBuf,
    writer: mcap::Writer<BufWriter<File>>,
    /// Schema ids by (name, schema): an external may declare its own schema for a type name.
    schemas: HashMap<(String, String), u16>,
    channels: HashMap<String, Channel>,
    /// The run's keys, decoded against its graph.
    routes: Routes,
    last_time: u64,
    /// The newest log time written into the file.
    written_time: u64,
    messages: u64,
    error: Option<RecordError>,
    /// Stamp of the last frame written (the trial end of an in-process run carries it).
    last_stamp: lida_core::Stamp,
    /// Foxglove's channels, drawn from the messages (the scene when the run info holds the
    /// world); `None` only while it draws.
    drawer: Option<Drawer>,
    /// Reused for each substep frame's JSON.
    json_buffer: Vec<u8>,
    /// The keys the recorder writes on by itself, made once.
    keys: OwnKeys,
    /// The key of each (kind, port) of an in-process cycle, under the graph's instance names,
    /// made once.
    /// The key of each slot of the in-process cycle.
    cycle_keys: Vec<String>,
    /// The two newest trials, held back while the run may rewind ([`Recorder::hold_trials`]).
    hold: Option<TrialHold>,
}

/// The keys of the channels the recorder writes without being given the key.
struct OwnKeys {
    /// The environment's sensory frames.
    frame: String,
    /// The environment's substep frames.
    substeps: String,
    /// The environment's trial ends (in process).
    trial: String,
}

impl OwnKeys {
    fn new(routes: &Routes) -> Self {
        Self {
            frame: routes.environment_key(&ports::ENVIRONMENT_FRAME),
            substeps: routes.environment_key(&ports::ENVIRONMENT_SUBSTEPS),
            trial: routes.environment_key(&ports::ENVIRONMENT_TRIAL),
        }
    }
}

impl Recorder {
    /// Creates the file and writes the run's metadata.
    pub fn create(path: &Path, info: &RunInfo) -> Result<Self, RecordError> {
        let file = File::create(path).map_err(|source| RecordError::Create {
            path: path.to_owned(),
            source,
        })?;
        let mcap_err = |e: mcap::McapError| RecordError::Mcap {
            path: path.to_owned(),
            reason: e.to_string(),
        };
        let mut writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .chunk_size(Some(CHUNK_SIZE))
            // The fastest zstd level: recording must stay cheap next to the cycle.
            .compression_level(1)
            // One thread: zstd's worker threads (mcap's default, one per core) hand every
            // chunk across threads and compete with the run for the cores.
            .compression_threads(0)
            .profile("lida")
            .create(BufWriter::new(file))
            .map_err(mcap_err)?;
        let graph = info
            .graph
            .clone()
            .unwrap_or_else(|| Arc::new(lida_config::default_graph().config));
        let metadata: BTreeMap<String, String> = [
            ("run_id", info.run_id.clone()),
            // The resolved graph that ran, as a graph file of its own: what a replay rebuilds.
            ("graph", graph.to_toml()),
            ("seed", info.seed.to_string()),
            ("agent_config", info.agent_config.clone()),
            ("world_config", info.world_config.clone()),
            ("git_revision", info.git_revision.clone()),
            ("placement", info.placement.clone()),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_owned(), v))
        .collect();
        writer
            .write_metadata(&mcap::records::Metadata {
                name: "lida.run".into(),
                metadata,
            })
            .map_err(mcap_err)?;
        let routes = Routes::new(&info.run_id, graph);
        Ok(Self {
            path: path.to_owned(),
            writer,
            schemas: HashMap::new(),
            channels: HashMap::new(),
            keys: OwnKeys::new(&routes),
            routes,
            last_time: 0,
            written_time: 0,
            messages: 0,
            error: None,
            last_stamp: lida_core::Stamp::default(),
            drawer: Some(Drawer::from_toml(&info.world_config, &info.agent_config)),
            json_buffer: Vec::new(),
            cycle_keys: Vec::new(),
            hold: None,
        })
    }

    /// Holds back the messages of the two newest trials, for a run that may rewind (`lida
    /// launch --restart`): a [`Recorder::rewind`] then drops the part rewound (see
    /// [`crate::hold`]).
    pub fn hold_trials(mut self) -> Self {
        self.hold = Some(TrialHold::default());
        self
    }

    /// Marks the recording as a free-run's (real-time factor `factor`): metadata `lida.mode`,
    /// which `lida replay --verify` reads to refuse it (a free-run's commands depend on when
    /// messages arrived, so they cannot be recomputed).
    pub fn mark_free_run(&mut self, factor: f64) -> Result<(), RecordError> {
        let metadata = [
            ("mode".to_owned(), "free-run".to_owned()),
            ("real_time_factor".to_owned(), factor.to_string()),
        ];
        let record = mcap::records::Metadata {
            name: "lida.mode".into(),
            metadata: metadata.into_iter().collect(),
        };
        self.writer
            .write_metadata(&record)
            .map_err(|e| self.mcap_err(e))
    }

    /// The run rewound to the start of `trial` (the `control/rewind` mark, `json`, arrived on
    /// `key`): drops the messages held of that trial and later, and writes the mark.
    pub fn rewind(&mut self, key: &str, trial: u32, json: &[u8]) -> Result<(), RecordError> {
        if let Some(hold) = &mut self.hold {
            let dropped = hold.rewind(trial);
            if dropped.already_written {
                tracing::warn!(
                    "the run rewound to trial {trial}, further back than the recording holds: \
                     it keeps part of the rewound cycles"
                );
            }
            for (channel, first) in &dropped.sequences {
                if let Some(c) = self.channels.values_mut().find(|c| c.id == *channel) {
                    c.sequence = first - 1;
                }
            }
            self.last_time = hold.last_log_time().unwrap_or(self.written_time);
            tracing::info!(
                "rewind to trial {trial}: dropped {} recorded messages",
                dropped.messages
            );
        }
        self.write_message(key, None, json)
    }

    fn mcap_err(&self, e: mcap::McapError) -> RecordError {
        RecordError::Mcap {
            path: self.path.clone(),
            reason: e.to_string(),
        }
    }

    /// Writes one message as it is.
    fn write_message(
        &mut self,
        key: &str,
        virtual_ns: Option<u64>,
        json: &[u8],
    ) -> Result<(), RecordError> {
        if !self.channels.contains_key(key) {
            self.add_channel(key)?;
        }
        // On the virtual clock: a message at its stamp's time, whatever order the sources
        // delivered it in; one without a stamp (stats, reports, rewinds) at the newest
        // virtual time before it.
        let time = virtual_ns.unwrap_or(self.last_time);
        self.last_time = self.last_time.max(time);
        let Some(channel) = self.channels.get_mut(key) else {
            return Ok(());
        };
        channel.sequence += 1;
        let header = mcap::records::MessageHeader {
            channel_id: channel.id,
            sequence: channel.sequence,
            log_time: time,
            publish_time: time,
        };
        let Some(hold) = &mut self.hold else {
            return self.write_now(&header, json);
        };
        hold.push(Held {
            channel: header.channel_id,
            sequence: header.sequence,
            log_time: time,
            virtual_ns: virtual_ns.unwrap_or(time),
            bytes: json.to_vec(),
        });
        for held in hold.ready() {
            self.write_held(held)?;
        }
        Ok(())
    }

    /// Writes a message held back.
    fn write_held(&mut self, held: Held) -> Result<(), RecordError> {
        let header = mcap::records::MessageHeader {
            channel_id: held.channel,
            sequence: held.sequence,
            log_time: held.log_time,
            publish_time: held.log_time,
        };
        self.write_now(&header, &held.bytes)
    }

    /// Writes a message into the file.
    fn write_now(
        &mut self,
        header: &mcap::records::MessageHeader,
        bytes: &[u8],
    ) -> Result<(), RecordError> {
        self.writer
            .write_to_known_channel(header, bytes)
            .map_err(|e| RecordError::Mcap {
                path: self.path.clone(),
                reason: e.to_string(),
            })?;
        self.written_time = self.written_time.max(header.log_time);
        self.messages += 1;
        Ok(())
    }

    /// A Foxglove channel's message, at virtual time `t`.
    fn write_drawn(
        &mut self,
        channel: &ViewChannel,
        t: u64,
        bytes: &[u8],
    ) -> Result<(), RecordError> {
        if !self.channels.contains_key(&channel.topic) {
            let schema = &channel.schema;
            let key = (
                schema.name.clone(),
                String::from_utf8_lossy(&schema.data).into_owned(),
            );
            let schema_id = match self.schemas.get(&key) {
                Some(id) => *id,
                None => {
                    let id = self
                        .writer
                        .add_schema(&schema.name, &schema.encoding, &schema.data)
                        .map_err(|e| self.mcap_err(e))?;
                    self.schemas.insert(key, id);
                    id
                }
            };
            let id = self
                .writer
                .add_channel(
                    schema_id,
                    &channel.topic,
                    channel.message_encoding,
                    &BTreeMap::new(),
                )
                .map_err(|e| self.mcap_err(e))?;
            self.channels
                .insert(channel.topic.clone(), Channel { id, sequence: 0 });
        }
        self.write_message(&channel.topic, Some(t), bytes)
    }

    /// Draws with the drawer (`draw` gets it and an emit that writes each drawn message).
    fn draw_with(
        &mut self,
        draw: impl FnOnce(&mut Drawer, &mut crate::view::Emit<'_>),
    ) -> Result<(), RecordError> {
        let Some(mut drawer) = self.drawer.take() else {
            return Ok(());
        };
        let mut result = Ok(());
        draw(&mut drawer, &mut |channel, t, bytes| {
            if result.is_ok() {
                result = self.write_drawn(channel, t, bytes);
            }
        });
        self.drawer = Some(drawer);
        result
    }

    /// The channel of `key`, with the schema of its port in the run's graph.
    fn add_channel(&mut self, key: &str) -> Result<(), RecordError> {
        let schema = self.routes.schema(key, self.routes.route(key));
        let schema_id = match self.schemas.get(&schema) {
            Some(id) => *id,
            None => {
                let id = self
                    .writer
                    .add_schema(&schema.0, "jsonschema", schema.1.as_bytes())
                    .map_err(|e| self.mcap_err(e))?;
                self.schemas.insert(schema, id);
                id
            }
        };
        let id = self
            .writer
            .add_channel(schema_id, key, "json", &BTreeMap::new())
            .map_err(|e| self.mcap_err(e))?;
        self.channels
            .insert(key.to_owned(), Channel { id, sequence: 0 });
        Ok(())
    }

    /// The run's keys, decoded against its graph.
    pub fn routes(&self) -> &Routes {
        &self.routes
    }

    /// Writes the JSON message that arrived on `key` at virtual time `virtual_ns`; `None`: the
    /// time of the message's own stamp, or of the last message if it has none. A sensory frame
    /// also draws the Foxglove scene (it is parsed once, for both).
    pub fn write(
        &mut self,
        key: &str,
        virtual_ns: Option<u64>,
        json: &[u8],
    ) -> Result<(), RecordError> {
        let route = self.routes.route(key);
        self.write_routed(key, route, virtual_ns, json)
    }

    /// As [`Recorder::write`], for a key already decoded into `route`.
    pub fn write_routed(
        &mut self,
        key: &str,
        route: Route,
        virtual_ns: Option<u64>,
        json: &[u8],
    ) -> Result<(), RecordError> {
        // metrics: every component's samples on the one channel.
        let key = if route == Route::Metrics {
            lida_metrics::METRICS_TOPIC
        } else {
            key
        };
        let frame = match route {
            Route::Frame => serde_json::from_slice::<Stamped<SensorFrame>>(json).ok(),
            _ => None,
        };
        let time = match &frame {
            Some(f) => virtual_ns.or(Some(f.stamp.virtual_ns)),
            None => virtual_ns.or_else(|| stamp_time(json)),
        };
        self.write_message(key, time, json)?;
        match frame {
            Some(frame) => self.frame_written(&frame.stamp, &frame.body),
            None => match crate::view::drawn(&self.routes, route) {
                Some(input) => self.draw_with(|drawer, emit| drawer.message(input, json, emit)),
                None => Ok(()),
            },
        }
    }

    /// Writes a sensory frame already at hand with its JSON (`json` must encode `frame`): as
    /// [`Recorder::write`] on the environment's frame key, without parsing the JSON back.
    pub fn write_frame(
        &mut self,
        frame: &Stamped<SensorFrame>,
        json: &[u8],
    ) -> Result<(), RecordError> {
        let key = std::mem::take(&mut self.keys.frame);
        let written = self.write_message(&key, Some(frame.stamp.virtual_ns), json);
        self.keys.frame = key;
        written?;
        self.frame_written(&frame.stamp, &frame.body)
    }

    /// After a frame: its scene, and its stamp for the trial end.
    fn frame_written(&mut self, stamp: &Stamp, frame: &SensorFrame) -> Result<(), RecordError> {
        if let Some(hold) = &mut self.hold {
            hold.saw_frame(stamp.trial, stamp.virtual_ns);
        }
        self.draw_with(|drawer, emit| drawer.frame(stamp, frame, emit))?;
        self.last_stamp = stamp.clone();
        Ok(())
    }

    /// Writes every message of an in-process cycle on the key its node would publish it on:
    /// `lida/<run>/<instance>/<port>` of the run's graph.
    pub fn write_cycle(&mut self, messages: &CycleMessages) -> Result<(), RecordError> {
        let virtual_ns = Some(messages.virtual_ns());
        let mut result = Ok(());
        let mut keys = std::mem::take(&mut self.cycle_keys);
        if keys.len() != messages.ports.len() {
            keys = messages
                .ports
                .iter()
                .map(|p| self.routes.key(&p.component, &p.port))
                .collect();
        }
        let encoded = messages.encode(&mut |slot, _, json| {
            if result.is_ok() {
                result = self.write_message(&keys[slot], virtual_ns, json);
            }
        });
        self.cycle_keys = keys;
        if let Err(e) = encoded {
            return Err(RecordError::Mcap {
                path: self.path.clone(),
                reason: format!("encoding a message of the cycle: {e}"),
            });
        }
        result?;
        let stamp = messages.stamp();
        if let Some(frame) = messages.frame() {
            self.frame_written(stamp, frame)?;
        }
        match messages.motor() {
            Some(sms) => self.draw_with(|drawer, emit| drawer.sms(stamp, sms, emit)),
            None => Ok(()),
        }
    }

    /// Writes one substep frame on the environment's `substeps` key.
    pub fn write_substep(&mut self, frame: &Stamped<SubstepFrame>) -> Result<(), RecordError> {
        let mut json = std::mem::take(&mut self.json_buffer);
        json.clear();
        if let Err(e) = serde_json::to_writer(&mut json, frame) {
            self.json_buffer = json;
            return Err(RecordError::Mcap {
                path: self.path.clone(),
                reason: format!("encoding a substep frame: {e}"),
            });
        }
        let key = std::mem::take(&mut self.keys.substeps);
        let written = self.write_message(&key, Some(frame.stamp.virtual_ns), &json);
        (self.keys.substeps, self.json_buffer) = (key, json);
        written
    }

    /// Messages written so far.
    pub fn messages(&self) -> u64 {
        self.messages
    }

    /// Writes the summary and indexes and closes the file; returns the message count.
    pub fn finish(mut self) -> Result<u64, RecordError> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        for held in self.hold.as_mut().map(TrialHold::drain).unwrap_or_default() {
            self.write_held(held)?;
        }
        self.writer.finish().map_err(|e| self.mcap_err(e))?;
        Ok(self.messages)
    }

    fn keep(&mut self, result: Result<(), RecordError>) {
        if let Err(e) = result
            && self.error.is_none()
        {
            tracing::error!("{e}");
            self.error = Some(e);
        }
    }
}

impl Observer for Recorder {
    fn wants_messages(&self) -> bool {
        true
    }

    fn on_messages(&mut self, messages: &Arc<CycleMessages>) {
        let result = self.write_cycle(messages);
        self.keep(result);
    }

    fn on_substeps(&mut self, frames: &[Stamped<SubstepFrame>]) {
        for frame in frames {
            let result = self.write_substep(frame);
            self.keep(result);
        }
    }

    fn on_trial_end(&mut self, trial: &TrialReport) {
        let key = self.keys.trial.clone();
        let json = trial_end_json(&self.last_stamp, &trial.metrics);
        let result = self.write(&key, None, &json);
        self.keep(result);
    }

    fn on_frame(&mut self, _frame: &Stamped<SensorFrame>) {}
    fn on_command(&mut self, _command: &MotorCommand) {}
    fn on_reward(&mut self, _stamp: &Stamp, _event: &RewardEvent) {}
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_in_process_run_is_recorded_under_the_graphs_instance_names() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let text = std::fs::read_to_string(root.join("agent_configs/graphs/lida_cycle.toml"))
            .unwrap()
            .replace("name = \"environment\"", "name = \"world\"")
            .replace("\"environment/frame\"", "\"world/frame\"");
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("renamed.toml"), text).unwrap();
        let graph = lida_config::load_graph(dir.path().join("renamed.toml")).unwrap();
        let (agent, world) = lida_config::load_pair(
            root.join("agent_configs/dynamic.toml"),
            root.join("world_configs/paper_arena.toml"),
        )
        .unwrap();
        let protocol = lida_runtime::Protocol {
            trials: 1,
            steps: 5,
            ..lida_runtime::Protocol::default()
        };
        let info = RunInfo {
            run_id: protocol.run_id.to_string(),
            world_config: toml::to_string(&world.config).unwrap(),
            graph: Some(Arc::new(graph.config)),
            ..RunInfo::default()
        };
        let path = dir.path().join("renamed.mcap");
        let mut recorder = Recorder::create(&path, &info).unwrap();
        // The renamed graph itself runs, as `lida run --graph` runs it.
        let renamed = info.graph.clone().unwrap();
        lida_runtime::run_graph_in_process(
            &renamed,
            &agent.config,
            &world.config,
            &protocol,
            &mut recorder,
            lida_runtime::RunControl::default(),
        )
        .unwrap();
        recorder.finish().unwrap();
        let channels: BTreeMap<String, String> = crate::inspect(&path)
            .unwrap()
            .channels
            .into_iter()
            .map(|c| (c.topic, c.schema))
            .collect();
        let run = &info.run_id;
        for (port, schema) in [
            ("world/frame", "lida.SensorFrame"),
            ("world/substeps", "lida.SubstepFrame"),
            ("world/trial", "lida.TrialEnd"),
            ("pam/percept", "lida.Percept"),
        ] {
            let topic = format!("lida/{run}/{port}");
            assert_eq!(
                channels.get(&topic).map(String::as_str),
                Some(schema),
                "{topic}"
            );
        }
        assert!(
            !channels.keys().any(|t| t.contains("/environment/")),
            "{channels:?}"
        );
        assert_eq!(channels["/lida/scene"], "foxglove.SceneUpdate");
        // Without the agent in the run info, an FSM's channel is named by its updates.
        let fsms: Vec<&String> = channels
            .keys()
            .filter(|t| t.starts_with("/lida/fsm/"))
            .collect();
        assert!(!fsms.is_empty(), "{channels:?}");
        assert!(
            fsms.iter()
                .all(|t| ["unwedger", "pusher", "finder"].contains(&&t["/lida/fsm/".len()..])),
            "{fsms:?}"
        );
    }

    #[test]
    fn stamp_time_reads_the_stamp_and_skips_the_rest() {
        let frame = br#"{"stamp":{"run_id":"r","trial":1,"step":2,"virtual_ns":150000000,"closing":false},"bits":3,"ranges":[0.1,null]}"#;
        assert_eq!(stamp_time(frame), Some(150_000_000));
        // Field order does not matter; messages without a stamp have no time.
        assert_eq!(
            stamp_time(br#"{"x":[1,2],"stamp":{"virtual_ns":7}}"#),
            Some(7)
        );
        assert_eq!(stamp_time(br#"{"component":"pam","processed":3}"#), None);
        assert_eq!(stamp_time(b"garbage"), None);
    }
}
