//! The understanding and attention phases of the LIDA cognitive cycle (section 2.4 of the
//! paper), each a plain [`lida_core::Component`]:
//!
//! - [`SensoryMemory`]: holds the boolean array sensed by the environment and feeds it to the
//!   dorsal stream (SMS) and to the feature detectors.
//! - [`Pam`]: feature detectors activating Perceptual Associative Memory nodes (NEAR and FAR per
//!   sensor, bump, stuck).
//! - [`CurrentSituationalModel`]: takes the percept and lets structure-building codelets build
//!   node structures over it.
//! - [`AttentionCodelet`]: concerned with the whole situation; forms a coalition.
//! - [`GlobalWorkspace`]: the competition for consciousness (threshold, refractory period) and
//!   the conscious broadcast.

mod attention;
mod csm;
mod pam;
mod sensory_memory;
mod workspace;

pub use attention::AttentionCodelet;
pub use csm::CurrentSituationalModel;
pub use pam::Pam;
pub use sensory_memory::SensoryMemory;
pub use workspace::GlobalWorkspace;
