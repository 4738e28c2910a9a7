//! The vocabulary every lida crate shares: stamps, typed messages, the sensory bit layout,
//! the configuration types of agents and worlds, seeded random streams and the [`Component`]
//! trait.
//!
//! This crate depends on serde and nothing heavier: no transport, no physics, no TOML parser.
//! A LIDA module is a plain struct implementing [`Component`] over these messages; a runtime
//! (in-process or distributed) moves the messages between modules.

pub mod bits;
pub mod component;
pub mod condition;
pub mod config;
pub mod messages;
pub mod seed;
pub mod stamp;

pub use bits::{BitLayout, BitSet};
pub use component::Component;
pub use condition::{CompiledCondition, FeatureNames, UnknownFeature};
pub use config::InvalidConfig;
pub use messages::*;
pub use seed::derive_seed;
pub use stamp::{RunId, Stamp};
