//! Checkpoints: what a run needs to go on from the start of a trial as if it had never
//! stopped. The world is rebuilt at every trial and every random stream is derived from
//! (seed, component, trial), so the start of a trial is a clean cut: the agent's memories
//! (each stateful module's [`ModuleState`]), the run's accounting so far ([`DriverState`]) and
//! the position in the trace are all there is.
//!
//! A [`StateDir`] keeps the newest complete checkpoint of a run (see [`crate::state_dir`]).

pub use crate::cycle::ModulesSnapshot;
use crate::driver::ProtocolDriver;
use crate::report::ReportBuilder;
use crate::run::Protocol;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

pub use crate::state_dir::{CHECKPOINT_FILE, CheckpointWriter, StateDir};

/// One module's state at the start of a trial (the SMS's is a [`lida_sms::SmsState`]), as
/// its JSON text: kept, copied, sent and written as it is, and parsed only to be put back.
/// (A `serde_json::Value` tree of the SMS's Q tables costs ~40 times as much to build and to
/// clone: at every trial's start, on the run's critical path.)
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(transparent)]
pub struct ModuleState(Box<serde_json::value::RawValue>);

impl ModuleState {
    /// The state of `value`.
    pub fn of<T: Serialize + ?Sized>(value: &T) -> Result<Self, serde_json::Error> {
        serde_json::value::to_raw_value(value).map(Self)
    }

    /// The state as a `T`.
    pub fn parse<T: serde::de::DeserializeOwned>(&self) -> Result<T, serde_json::Error> {
        serde_json::from_str(self.0.get())
    }

    /// Its JSON text.
    pub fn json(&self) -> &str {
        self.0.get()
    }
}

impl PartialEq for ModuleState {
    fn eq(&self, other: &Self) -> bool {
        self.json() == other.json()
    }
}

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

/// A [`RunCheckpoint`] whose module states are still a [`ModulesSnapshot`]: what an
/// in-process run hands its checkpoint hook, cheap to take; [`PendingCheckpoint::build`]
/// makes the checkpoint (on a writer's thread, see [`crate::CheckpointWriter`]).
#[derive(Clone, Debug)]
pub struct PendingCheckpoint {
    /// The run.
    pub protocol: Protocol,
    /// Where the protocol is.
    pub driver: DriverState,
    /// Every stateful module's state.
    pub modules: ModulesSnapshot,
    /// The length of the run's trace up to this trial, if it writes one.
    pub trace_len: Option<u64>,
}

impl PendingCheckpoint {
    /// The checkpoint.
    pub fn build(self) -> Result<RunCheckpoint, CheckpointError> {
        Ok(RunCheckpoint {
            protocol: self.protocol,
            driver: self.driver,
            modules: self.modules.states()?,
            trace_len: self.trace_len,
        })
    }

    /// The trial it resumes at.
    pub fn trial(&self) -> u32 {
        self.driver.trial
    }
}

/// What a component publishes at the start of every trial on its
/// `lida_graph::ports::CHECKPOINT_PORT`: a stateful module's [`ModuleState`], or the
/// environment's [`DriverState`] as JSON.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ComponentCheckpoint {
    /// The trial that starts.
    pub trial: u32,
    /// The state.
    pub state: ModuleState,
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
