//! The Sensory Motor System (SMS) of the paper's figure 3, as plain structs with no transport.
//!
//! - [`network`]: the priority network of FSMs (higher suppresses lower), triggers, persistence.
//! - [`rewards`]: one rewards database (a Q table) per FSM and the update of eq. (1).
//! - [`errors`]: one errors database (n errors, s sign switches) per FSM.
//! - [`noise`]: seeded Gaussian noise on an FSM's rewards.
//! - [`policy`]: learning-rate policies behind a trait, in a registry keyed by TOML name.
//! - [`schedule`]: reward schedules and handcoded rules, compiled from the agent config.
//! - [`checkpoint`]: the state that lasts across trials, saved and restored as one value.
//! - [`switch`]: policy switches during a run, declared or live.
//! - [`sms`]: the module itself: behaviour in, dorsal-stream bits in, conscious broadcast in,
//!   motor command and reward events out.

pub mod checkpoint;
pub mod errors;
pub mod fsm;
pub mod network;
pub mod noise;
mod pending;
pub mod policy;
pub mod rewards;
pub mod schedule;
pub mod sms;
pub mod switch;

pub use checkpoint::{RestoreError, SmsState};
pub use errors::{EntryHistory, ErrorMemory};
pub use policy::{LearningRatePolicy, PolicyError, PolicyRegistry, Rate, UpdateContext};
pub use rewards::QTable;
pub use sms::{SensoryMotorSystem, SmsInput, SmsOutput};
pub use switch::{AppliedSwitch, SwitchRejected, SwitchRequest, SwitchSource, SwitchesState};
