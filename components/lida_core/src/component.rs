//! The component trait: a LIDA module as a plain struct with a step function over typed messages.

/// A module of the cognitive cycle. It is built from its config by its own constructor, is told
/// when a trial starts, and turns the inputs of one sensory cycle into its outputs. It never
/// touches a transport, a clock or a global random generator: runtimes (in-process or
/// distributed) gather its inputs and deliver its outputs.
pub trait Component {
    /// Inputs of one cycle.
    type Input<'a>;
    /// Outputs of one cycle.
    type Output;
    /// Stable name: used in key expressions, logs and random-stream derivation.
    fn name(&self) -> &'static str;
    /// Called before the first cycle of every trial (state that lives across trials stays).
    fn start_trial(&mut self, _trial: u32) {}
    /// Processes the inputs of one sensory cycle.
    fn process(&mut self, input: Self::Input<'_>) -> Self::Output;
}
