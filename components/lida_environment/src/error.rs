//! The environment's error type. The config reaching [`crate::World::new`] has normally been
//! validated by `lida_config`; `World::new` checks it again with the same check
//! (`lida_core::config::check_world`, the world schema's), so that a bad config is an error and
//! never a panic deep inside the physics engine.

use lida_core::config::WorldConfig;

/// What can go wrong building or driving a [`crate::World`].
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum WorldError {
    /// A config value the simulation cannot run with (the world schema's words).
    #[error("invalid world config: {0}")]
    Invalid(lida_core::InvalidConfig),
    /// An `[[event]]` or `[[regime]]` that cannot be applied (an unknown path, a value of the
    /// wrong type or out of range, a bad regime).
    #[error("invalid world change: {0}")]
    Change(#[from] lida_core::InvalidConfig),
    /// [`crate::World::apply`] got a command index the robot does not have.
    #[error("command index {index} out of range: the robot has {count} commands")]
    CommandOutOfRange {
        /// The index asked for.
        index: usize,
        /// Number of configured commands.
        count: usize,
    },
}

/// Checks everything the simulation needs; the first problem found is returned.
pub(crate) fn validate(config: &WorldConfig) -> Result<(), WorldError> {
    lida_core::config::check_world(config).map_err(WorldError::Invalid)
}
