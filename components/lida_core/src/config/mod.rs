//! Configuration types of worlds and agents, as they appear in TOML.
//!
//! These are plain serde structs with `deny_unknown_fields` and a doc comment on every field.
//! Parsing files, merging an agent with its base and validating cross references lives in the
//! `lida_config` crate; everything downstream takes these types as already valid.

pub mod agent;
pub mod world;

pub use agent::*;
pub use world::*;
