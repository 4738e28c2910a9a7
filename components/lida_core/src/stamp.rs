//! Stamps: every message says which run, trial and step it belongs to, and when in virtual time.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::sync::Arc;

/// Identifier of one run. Namespaces everything a run touches (keys, services, files).
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(transparent)]
pub struct RunId(pub Arc<str>);

impl RunId {
    /// Wraps a string as a run id.
    pub fn new(id: impl AsRef<str>) -> Self {
        Self(Arc::from(id.as_ref()))
    }

    /// The run id as text.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl fmt::Display for RunId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl Default for RunId {
    fn default() -> Self {
        Self::new("local")
    }
}

/// Where a message sits in a run. The environment owns time: it creates stamps and every
/// downstream message copies the stamp of the frame it was computed from.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
pub struct Stamp {
    /// The run this message belongs to.
    pub run_id: RunId,
    /// Trial index, from 0.
    pub trial: u32,
    /// Step within the trial, from 0. A trial of S steps has sensory cycles 0..=S: the last
    /// one only senses, so that the command of step S-1 gets its reward update.
    pub step: u32,
    /// Virtual time since the start of the run, in nanoseconds. Monotonic across trials.
    pub virtual_ns: u64,
    /// The trial's closing cycle: the world is sensed and the last command rewarded, but no
    /// new command is issued.
    #[serde(default)]
    pub closing: bool,
}

impl Stamp {
    /// Virtual time in seconds.
    pub fn virtual_s(&self) -> f64 {
        self.virtual_ns as f64 * 1e-9
    }
}
