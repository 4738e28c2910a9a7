//! Checkpoints: what a run needs to go on from the start of a trial as if it had never
//! stopped. The world is rebuilt at every trial and every random stream is derived from
//! (seed, component, trial), so the start of a trial is a clean cut: the agent's memories
//! (each stateful module's [`ModuleState`]), the run's accounting so far ([`DriverState`]) and
//! the position in the trace are all there is.
//!
//! A [`StateDir`] keeps the newest complete checkpoint of a run as `checkpoint.json`, written
//! atomically (a temporary file in the same directory, then a rename), so a run killed at any
//! moment leaves the previous checkpoint or the new one, never half of one.

use crate::driver::ProtocolDriver;
use crate::report::ReportBuilder;
use crate::run::Protocol;
use lida_config::AgentModules;
use lida_graph::ComponentKind;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// One module's state at the start of a trial, as JSON (the SMS's is a
/// [`lida_sms::SmsState`]).
pub type ModuleState = serde_json::Value;

/// Why a checkpoint could not be taken, read or put back.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// A state did not (de)serialize.
    #[error("checkpoint of `{component}`: {source}")]
    Json {
        /// The component.
        component: String,
        /// serde's words.
        source: serde_json::Error,
    },
    /// The SMS's state does not fit the agent.
    #[error("checkpoint of `sms`: {0}")]
    Sms(#[from] lida_sms::RestoreError),
    /// The state directory could not be read or written.
    #[error("state directory {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS's words.
        source: std::io::Error,
    },
    /// A checkpoint is of another run (its protocol differs from the one resumed).
    #[error("checkpoint {path} is of another run: {why}")]
    OtherRun {
        /// The file.
        path: PathBuf,
        /// What differs.
        why: String,
    },
}

/// The components whose module keeps state across trials (the others start every trial
/// afresh): the SMS (its rewards and errors databases, policies, switches) and the Global
/// Workspace (its count of broadcasts).
pub fn is_stateful(kind: ComponentKind) -> bool {
    matches!(kind, ComponentKind::Sms | ComponentKind::GlobalWorkspace)
}

/// The state of `kind`'s module that lasts across trials, or `None` if it keeps none.
pub fn module_state(
    modules: &AgentModules,
    kind: ComponentKind,
) -> Result<Option<ModuleState>, CheckpointError> {
    let json = |component: &str, r: Result<ModuleState, serde_json::Error>| {
        r.map(Some).map_err(|source| CheckpointError::Json {
            component: component.to_owned(),
            source,
        })
    };
    match kind {
        ComponentKind::Sms => {
            let state = modules
                .sms
                .checkpoint()
                .and_then(|s| serde_json::to_value(&s));
            json("sms", state)
        }
        ComponentKind::GlobalWorkspace => json(
            "global_workspace",
            serde_json::to_value(modules.workspace.broadcasts()),
        ),
        _ => Ok(None),
    }
}

/// Puts a [`module_state`] of `kind` back into freshly built `modules`.
pub fn restore_module(
    modules: &mut AgentModules,
    kind: ComponentKind,
    state: &ModuleState,
) -> Result<(), CheckpointError> {
    let json = |source| CheckpointError::Json {
        component: kind.name().to_owned(),
        source,
    };
    match kind {
        ComponentKind::Sms => {
            let state: lida_sms::SmsState = serde_json::from_value(state.clone()).map_err(json)?;
            modules.sms.restore(&state)?;
        }
        ComponentKind::GlobalWorkspace => {
            let broadcasts: u64 = serde_json::from_value(state.clone()).map_err(json)?;
            modules.workspace.set_broadcasts(broadcasts);
        }
        _ => {}
    }
    Ok(())
}

/// Every stateful module's state, by component kind name.
pub fn modules_state(
    modules: &AgentModules,
) -> Result<BTreeMap<String, ModuleState>, CheckpointError> {
    let mut states = BTreeMap::new();
    for kind in ComponentKind::ALL {
        if let Some(state) = module_state(modules, kind)? {
            states.insert(kind.name().to_owned(), state);
        }
    }
    Ok(states)
}

/// Puts every state of [`modules_state`] back.
pub fn restore_modules(
    modules: &mut AgentModules,
    states: &BTreeMap<String, ModuleState>,
) -> Result<(), CheckpointError> {
    for kind in ComponentKind::ALL {
        if let Some(state) = states.get(kind.name()) {
            restore_module(modules, kind, state)?;
        }
    }
    Ok(())
}

/// What a component publishes at the start of every trial on its
/// `lida_graph::ports::CHECKPOINT_PORT`: a stateful module's [`ModuleState`], or the
/// environment's [`DriverState`] as JSON.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ComponentCheckpoint {
    /// The trial that starts.
    pub trial: u32,
    /// The state.
    pub state: serde_json::Value,
}

/// The protocol's position and accounting at the start of a trial.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DriverState {
    /// The trial about to start.
    pub trial: u32,
    /// Cycles run before it (virtual time is cycles × step).
    pub cycles: u64,
    /// The report's accounting of the trials before it.
    pub report: ReportBuilder,
}

/// A run's checkpoint at the start of trial `driver.trial`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunCheckpoint {
    /// The run (resuming checks it is the same).
    pub protocol: Protocol,
    /// Where the protocol is.
    pub driver: DriverState,
    /// Every stateful module's state, by component kind name.
    pub modules: BTreeMap<String, ModuleState>,
    /// The length of the run's trace up to this trial, if it writes one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trace_len: Option<u64>,
}

impl RunCheckpoint {
    /// The trial it resumes at.
    pub fn trial(&self) -> u32 {
        self.driver.trial
    }
}

impl ProtocolDriver {
    /// The driver's state if it is at the start of a trial (just after
    /// [`crate::Action::ResetWorld`], before the trial's first cycle), else `None`.
    pub fn checkpoint(&self) -> Option<DriverState> {
        let trial = self.trial_start()?;
        Some(DriverState {
            trial,
            cycles: self.cycles(),
            report: self.report_builder().clone(),
        })
    }
}

/// The directory a run keeps its newest checkpoint in.
#[derive(Clone, Debug)]
pub struct StateDir {
    path: PathBuf,
}

/// The checkpoint's file name in a state directory.
pub const CHECKPOINT_FILE: &str = "checkpoint.json";

impl StateDir {
    /// The state directory at `path`, created if missing.
    pub fn create(path: &Path) -> Result<Self, CheckpointError> {
        std::fs::create_dir_all(path).map_err(|source| CheckpointError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Ok(Self {
            path: path.to_path_buf(),
        })
    }

    /// The directory.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Writes `name` atomically: a temporary file beside it, synced, then renamed over it.
    pub fn write_atomic(&self, name: &str, bytes: &[u8]) -> Result<(), CheckpointError> {
        let target = self.path.join(name);
        let temp = self.path.join(format!(".{name}.tmp"));
        let io = |source| CheckpointError::Io {
            path: target.clone(),
            source,
        };
        let mut file = std::fs::File::create(&temp).map_err(io)?;
        file.write_all(bytes).map_err(io)?;
        file.sync_all().map_err(io)?;
        std::fs::rename(&temp, &target).map_err(io)
    }

    /// Replaces the checkpoint with `checkpoint`.
    pub fn save(&self, checkpoint: &RunCheckpoint) -> Result<(), CheckpointError> {
        let bytes = serde_json::to_vec(checkpoint).map_err(|source| CheckpointError::Json {
            component: "run".into(),
            source,
        })?;
        self.write_atomic(CHECKPOINT_FILE, &bytes)
    }

    /// The newest checkpoint, if one was saved.
    pub fn load(&self) -> Result<Option<RunCheckpoint>, CheckpointError> {
        let path = self.path.join(CHECKPOINT_FILE);
        let bytes = match std::fs::read(&path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(source) => return Err(CheckpointError::Io { path, source }),
        };
        serde_json::from_slice(&bytes)
            .map(Some)
            .map_err(|source| CheckpointError::Json {
                component: format!("run ({})", path.display()),
                source,
            })
    }
}

/// Checks that `checkpoint` is of the run `protocol` describes (run id aside: a resumed
/// launch may get a fresh one).
pub fn check_same_run(
    path: &Path,
    checkpoint: &RunCheckpoint,
    protocol: &Protocol,
) -> Result<(), CheckpointError> {
    let saved = &checkpoint.protocol;
    let differs = [
        ("seed", saved.seed != protocol.seed),
        ("trials", saved.trials != protocol.trials),
        ("steps", saved.steps != protocol.steps),
        ("sample_every", saved.sample_every != protocol.sample_every),
        ("tracked_fsm", saved.tracked_fsm != protocol.tracked_fsm),
    ];
    match differs.iter().find(|(_, d)| *d) {
        Some((field, _)) => Err(CheckpointError::OtherRun {
            path: path.to_path_buf(),
            why: format!("its {field} differs"),
        }),
        None => Ok(()),
    }
}
