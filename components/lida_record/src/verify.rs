//! `lida replay --verify`: rebuild the agent from the configs a recording holds, feed it the
//! recorded frames in order, and check that every SMS output — motor command and reward update
//! — equals the recorded one; report the first divergence. Live learning-rate switches the SMS
//! reported (with the stamp each took effect at) are declared in the recomputation there, and
//! live parameter changes (`lida param set`) are made again at the cycles they took effect.

use crate::readable::{self, Cut};
use lida_core::config::{AgentConfig, SwitchConfig, WorldConfig};
use lida_core::{SensorFrame, SmsCycle, Stamped};
use lida_graph::ports;
use lida_runtime::{BuildContext, Executor};
use lida_sms::{AppliedSwitch, SwitchSource};
use serde::Deserialize;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;

/// The first place where the recomputation differs from the recording.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Divergence {
    /// Trial of the cycle.
    pub trial: u32,
    /// Step of the cycle.
    pub step: u32,
    /// Path of the differing field in the SMS output (`command.command`, `reward.update.q_after`).
    pub field: String,
    /// The recorded value (JSON).
    pub recorded: String,
    /// The recomputed value (JSON).
    pub recomputed: String,
}

/// The outcome of a verification.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Verification {
    /// Cycles checked.
    pub cycles: u64,
    /// Live learning-rate switches the recording holds, declared in the recomputation at the
    /// stamps the SMS reported.
    pub live_switches: usize,
    /// Live parameter changes the recording holds, made again in the recomputation at the
    /// cycles they took effect.
    pub param_changes: usize,
    /// For a recording the recorder did not finish: where its whole records end (the cycles
    /// checked are those before).
    pub cut: Option<Cut>,
    /// Trial and step of the last cycle checked.
    pub last: Option<(u32, u32)>,
    /// The trials the run rewound to (`control/rewind` marks of a `lida launch --restart`),
    /// in order. The recording holds each rewound cycle once (the recorder drops the part
    /// rewound; of a recorder that did not, the part before the mark is left out here).
    pub rewinds: Vec<u32>,
    /// The first divergence, if any.
    pub divergence: Option<Divergence>,
}

/// The first differing path between two JSON values.
fn first_difference(
    path: &str,
    recorded: &Value,
    recomputed: &Value,
) -> Option<(String, String, String)> {
    match (recorded, recomputed) {
        (Value::Object(a), Value::Object(b)) => {
            let mut keys: Vec<&String> = a.keys().chain(b.keys()).collect();
            keys.sort();
            keys.dedup();
            keys.into_iter().find_map(|k| {
                let sub = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                first_difference(
                    &sub,
                    a.get(k).unwrap_or(&Value::Null),
                    b.get(k).unwrap_or(&Value::Null),
                )
            })
        }
        _ if recorded == recomputed => None,
        _ => Some((
            path.to_owned(),
            recorded.to_string(),
            recomputed.to_string(),
        )),
    }
}

/// What a recording holds that verification needs: the configs and seed of the run, and the
/// recorded frames with the SMS output of each, in recording order.
struct Recording {
    graph: std::sync::Arc<lida_graph::Graph>,
    agent: AgentConfig,
    world: WorldConfig,
    seed: u64,
    frames: Vec<Stamped<SensorFrame>>,
    outputs: Vec<Value>,
    /// The live policy switches the SMS reported applied, as declared switches.
    live_switches: Vec<SwitchConfig>,
    /// The live parameter changes the instances reported applied.
    param_changes: Vec<lida_runtime::ParamChange>,
    /// For a recording the recorder did not finish: where its whole records end.
    cut: Option<Cut>,
    /// The trials rewound to.
    rewinds: Vec<u32>,
}

/// The `lida.run` metadata of a recording (from its summary, or for one the recorder did not
/// finish from its whole records), and where such a recording's whole records end.
pub(crate) fn run_metadata(
    path: &Path,
    bytes: &[u8],
) -> Result<(BTreeMap<String, String>, Option<Cut>), String> {
    let summary = mcap::Summary::read(bytes).ok().flatten();
    let (all, cut) = match &summary {
        Some(summary) => {
            let all = summary
                .metadata_indexes
                .iter()
                .filter_map(|i| mcap::read::metadata(bytes, i).ok())
                .map(|m| (m.name, m.metadata))
                .collect::<BTreeMap<_, _>>();
            (all, None)
        }
        None => {
            let cut = readable::cut(bytes)
                .ok_or_else(|| format!("{}: its summary cannot be read", path.display()))?;
            (readable::metadata(bytes, &cut), Some(cut))
        }
    };
    let mut meta = all.get("lida.run").cloned().ok_or_else(|| {
        let where_ = cut
            .map(|c| format!(" in its readable part ({c})"))
            .unwrap_or_default();
        format!("{}: no lida.run metadata{where_}", path.display())
    })?;
    // A free-run's mark (`lida.mode`), written when its start was seen.
    if let Some(mode) = all.get("lida.mode") {
        meta.extend(mode.clone());
    }
    Ok((meta, cut))
}

/// A rewind's mark (`json`, on `topic`): leaves out what a recorder that did not hold trials
/// back kept of the part rewound; the trial rewound to.
fn rewind(
    json: &[u8],
    topic: &str,
    frames: &mut Vec<Stamped<SensorFrame>>,
    outputs: &mut Vec<Value>,
) -> Result<u32, String> {
    let trial = serde_json::from_slice::<crate::hold::RewindMark>(json)
        .map_err(|e| format!("{topic}: not a rewind mark: {e}"))?
        .trial;
    frames.retain(|f| f.stamp.trial < trial);
    outputs.retain(|o| lida_core::Stamp::deserialize(&o["stamp"]).is_ok_and(|s| s.trial < trial));
    Ok(trial)
}

/// The resolved graph a recording's `lida.run` metadata holds (the paper's if it holds none).
fn recorded_graph(
    path: &Path,
    meta: &BTreeMap<String, String>,
) -> Result<lida_graph::Graph, String> {
    let Some(text) = meta.get("graph") else {
        return Ok(lida_config::default_graph().config);
    };
    let source = lida_config::SourceFile {
        path: std::path::PathBuf::from(format!("{} (its graph)", path.display())),
        text: text.clone(),
    };
    lida_config::parse_graph(source)
        .map(|g| g.config)
        .map_err(|e| format!("recorded graph: {e}"))
}

/// The agent and world configs and the seed a recording's `lida.run` metadata holds.
fn recorded_configs(
    meta: &BTreeMap<String, String>,
) -> Result<(AgentConfig, WorldConfig, u64), String> {
    let get = |k: &str| meta.get(k).cloned().unwrap_or_default();
    let agent: AgentConfig =
        toml::from_str(&get("agent_config")).map_err(|e| format!("recorded agent config: {e}"))?;
    let world: WorldConfig =
        toml::from_str(&get("world_config")).map_err(|e| format!("recorded world config: {e}"))?;
    let seed: u64 = get("seed")
        .parse()
        .map_err(|e| format!("recorded seed: {e}"))?;
    Ok((agent, world, seed))
}

/// A free-run's recording (marked `lida.mode`) cannot be verified: say so plainly.
fn refuse_free_run(path: &Path, meta: &BTreeMap<String, String>) -> Result<(), String> {
    if meta.get("mode").map(String::as_str) != Some("free-run") {
        return Ok(());
    }
    let factor = meta.get("real_time_factor").cloned().unwrap_or_default();
    Err(format!(
        "{} is the recording of a free-run (real-time factor {factor}): what a free-run does \
         depends on when each message arrived, so it cannot be recomputed; only lockstep \
         recordings verify",
        path.display()
    ))
}

/// Reads the recording at `path`: its `lida.run` metadata and its frame and SMS output
/// messages, which must pair up one to one. Of a recording the recorder did not finish, only
/// the whole chunks are read, and the cycles whose frame and output both made it.
fn read_recording(path: &Path) -> Result<Recording, String> {
    let bytes = readable::read(path)?;
    let (meta, cut) = run_metadata(path, &bytes)?;
    refuse_free_run(path, &meta)?;
    let (agent, world, seed) = recorded_configs(&meta)?;
    // Keys decode against the graph that ran (its metadata; else the paper's), as replayed.
    let graph = std::sync::Arc::new(recorded_graph(path, &meta)?);
    let run_id = meta.get("run_id").cloned().unwrap_or_default();
    let routes = crate::Routes::new(&run_id, graph.clone());
    let commands = routes.graph().command_source().cloned();
    let sms = routes.graph().learner_name().to_owned(); // whose switches are replayed
    let mut frames = Vec::new();
    let mut outputs = Vec::new();
    let mut live_switches = Vec::new();
    let mut param_changes = Vec::new();
    let mut rewinds = Vec::new();
    for message in mcap::MessageStream::new(&bytes).map_err(|e| e.to_string())? {
        let m = match message {
            Ok(m) => m,
            // An unfinished recording: what came before the cut is what there is.
            Err(_) if cut.is_some() => break,
            Err(e) => return Err(format!("{}: {e}", path.display())),
        };
        match routes.route(&m.channel.topic) {
            crate::Route::Frame => frames.push(
                serde_json::from_slice::<Stamped<SensorFrame>>(&m.data)
                    .map_err(|e| format!("frame: {e}"))?,
            ),
            crate::Route::Port(id) if routes.port_ref(id) == commands => outputs.push(
                serde_json::from_slice::<Value>(&m.data).map_err(|e| format!("sms output: {e}"))?,
            ),
            crate::Route::Other => live_change(
                routes.split(&m.channel.topic),
                &sms,
                &m.data,
                &mut live_switches,
                &mut param_changes,
            )?,
            crate::Route::Rewind => {
                rewinds.push(rewind(
                    &m.data,
                    &m.channel.topic,
                    &mut frames,
                    &mut outputs,
                )?);
            }
            _ => {}
        }
    }
    if let Some(cut) = &cut {
        let whole = frames.len().min(outputs.len());
        if whole == 0 {
            return Err(format!(
                "{}: no whole cycle to verify ({cut})",
                path.display()
            ));
        }
        frames.truncate(whole);
        outputs.truncate(whole);
    }
    if frames.len() != outputs.len() {
        return Err(format!(
            "{} frames but {} SMS outputs recorded",
            frames.len(),
            outputs.len()
        ));
    }
    Ok(Recording {
        graph,
        agent,
        world,
        seed,
        frames,
        outputs,
        live_switches,
        param_changes,
        cut,
        rewinds,
    })
}

/// A message of `component/port` (`split`) that is a live change: a learning-rate switch
/// the SMS `sms` applied (kept as the switch to declare), or a parameter change an instance
/// made; anything else is left.
fn live_change(
    split: Option<(&str, &str)>,
    sms: &str,
    data: &[u8],
    live_switches: &mut Vec<SwitchConfig>,
    param_changes: &mut Vec<lida_runtime::ParamChange>,
) -> Result<(), String> {
    match split {
        Some((component, ports::APPLIED_PORT)) if component == sms => {
            let applied: AppliedSwitch =
                serde_json::from_slice(data).map_err(|e| format!("learning-rate switch: {e}"))?;
            if applied.source == SwitchSource::Live {
                live_switches.push(applied.as_declared());
            }
        }
        Some((_, ports::PARAM_APPLIED_PORT)) => param_changes
            .push(serde_json::from_slice(data).map_err(|e| format!("live parameter change: {e}"))?),
        _ => {}
    }
    Ok(())
}

/// Verifies the recording at `path`.
pub fn verify(path: &Path) -> Result<Verification, String> {
    let Recording {
        graph,
        mut agent,
        world,
        seed,
        frames,
        outputs,
        live_switches,
        param_changes,
        cut,
        rewinds,
    } = read_recording(path)?;
    let last = frames.last().map(|f| (f.stamp.trial, f.stamp.step));
    let switches = live_switches.len();
    agent.sms.switch.extend(live_switches);
    let policies = lida_sms::PolicyRegistry::with_builtins();
    let ctx = BuildContext::new(&agent, &world, seed, &policies)
        .map_err(|e| format!("recorded configs: {e}"))?;
    let mut cycle = Executor::new(&graph, &ctx).map_err(|e| format!("recorded graph: {e}"))?;
    let changes = param_changes.len();
    let mut retuner = retuner(&graph, &ctx, param_changes)?;
    let mut trial = None;
    for (i, (frame, recorded)) in frames.iter().zip(&outputs).enumerate() {
        if trial != Some(frame.stamp.trial) {
            trial = Some(frame.stamp.trial);
            cycle.start_trial(frame.stamp.trial);
        }
        cycle
            .retune(&mut retuner, &frame.stamp)
            .map_err(|e| e.to_string())?;
        let out = cycle.step(frame.clone()).map_err(|e| {
            format!(
                "recomputing trial {} step {}: {e}",
                frame.stamp.trial, frame.stamp.step
            )
        })?;
        let recomputed = SmsCycle {
            broadcast: out.broadcast,
            codelet: out.codelet,
            command: out.command,
            reward: out.reward,
        };
        let recomputed = serde_json::to_value(&recomputed).map_err(|e| e.to_string())?;
        // The bodies: the stamp is the frame's, which the cycle was recomputed from.
        let recorded = &recorded["body"];
        if let Some((field, recorded, recomputed)) = first_difference("", recorded, &recomputed) {
            return Ok(Verification {
                cycles: i as u64,
                live_switches: switches,
                param_changes: changes,
                cut,
                last,
                rewinds,
                divergence: Some(Divergence {
                    trial: frame.stamp.trial,
                    step: frame.stamp.step,
                    field,
                    recorded,
                    recomputed,
                }),
            });
        }
    }
    Ok(Verification {
        cycles: frames.len() as u64,
        live_switches: switches,
        param_changes: changes,
        cut,
        last,
        rewinds,
        divergence: None,
    })
}

/// The recorded live parameter changes, each to be made again at the cycle it took effect.
fn retuner(
    graph: &lida_graph::Graph,
    ctx: &BuildContext<'_>,
    changes: Vec<lida_runtime::ParamChange>,
) -> Result<lida_runtime::Retuner, String> {
    let mut retuner = lida_runtime::Retuner::new(graph);
    for c in changes {
        let at = (c.trial, c.step);
        let what = c.describe();
        let request = lida_runtime::ParamRequest {
            instance: c.instance,
            field: c.field,
            value: c.value,
            request: c.request,
        };
        retuner
            .ask(request, ctx, Some(at))
            .map_err(|e| format!("the recorded change {what}: {e}"))?;
    }
    Ok(retuner)
}
