//! Configuration types of worlds and agents, as they appear in TOML.
//!
//! These are plain serde structs with `deny_unknown_fields` and a doc comment on every field.
//! Parsing files, merging an agent with its base and validating cross references lives in the
//! `lida_config` crate; everything downstream takes these types as already valid.

pub mod agent;
pub mod change;
pub mod schema;
pub mod setting;
pub mod world;
mod world_check;

pub use agent::*;
pub use change::*;
pub use setting::{Setting, all_paths, parse_set};
pub use world::*;
pub use world_check::check_world;

/// A config value that a module could not use, located by its path in the agent or world
/// file (e.g. `sms.fsm.pusher.state_bits[2]`). The loader turns the path into file and line.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct InvalidConfig {
    /// Dotted path of the offending field, with `[i]` for array elements.
    pub path: String,
    /// What is wrong with it.
    pub message: String,
    /// For an unknown name: the names that would have been accepted (for "did you mean").
    pub candidates: Vec<String>,
    /// What was most likely meant, when the module knows (e.g. a value in the right type);
    /// otherwise "did you mean" is the closest of `candidates`.
    pub suggestion: Option<String>,
}

impl InvalidConfig {
    /// An invalid value at `path`.
    pub fn new(path: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            path: path.into(),
            message: message.into(),
            candidates: Vec::new(),
            suggestion: None,
        }
    }

    /// The same complaint, saying what was most likely meant.
    pub fn with_suggestion(mut self, suggestion: impl Into<String>) -> Self {
        self.suggestion = Some(suggestion.into());
        self
    }

    /// An unknown name at `path`, with the names that exist.
    pub fn unknown<'a>(
        path: impl Into<String>,
        what: &str,
        name: &str,
        candidates: impl IntoIterator<Item = &'a str>,
    ) -> Self {
        Self {
            path: path.into(),
            message: format!("unknown {what} `{name}`"),
            candidates: candidates.into_iter().map(str::to_owned).collect(),
            suggestion: None,
        }
    }
}

impl std::fmt::Display for InvalidConfig {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.path, self.message)
    }
}

impl std::error::Error for InvalidConfig {}

/// Whether `x` is zero: optional numbers that default to 0 are left out of a config's JSON
/// form, so a config that does not use them serializes (and hashes) as before they existed.
fn is_zero(x: &f64) -> bool {
    *x == 0.0
}
