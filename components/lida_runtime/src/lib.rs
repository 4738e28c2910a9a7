//! Runs agents in their world.
//!
//! - [`checkpoint`]: a run's state at the start of a trial (memories, accounting), kept in a
//!   state directory, to resume or rewind a run without changing its result.
//! - [`module`]: the one module interface ([`Module`]) and the typed bodies of the cycle's
//!   messages ([`Body`]).
//! - [`registry`]: one row per module kind: its ports, constructor, config section, docs and
//!   whether it keeps state.
//! - [`schedule`]: a graph resolved to the data edges of a cycle in topological order.
//! - [`cycle`]: the [`Executor`]: a schedule run in process over the registry's modules.
//! - [`driver`]: the run protocol as a pure state machine (no world, no transport, no clock)
//!   that every executor drives: in process, the lockstep environment node, free-run.
//! - [`run`]: the paper's protocol (trials × steps, the world reset at each trial, memories
//!   kept), lockstep, with an [`Observer`] for traces and recordings, and its [`RunReport`].
//! - [`params`]: live parameters: an instance rebuilt with one field changed, validated as
//!   at load, in place at a stamp the run chooses; each change an event.
//! - [`state_dir`]: where a run keeps its newest checkpoint, written atomically off the run's
//!   thread.

pub mod checkpoint;
pub mod cycle;
pub mod driver;
pub mod module;
mod modules;
pub mod params;
pub mod registry;
pub mod report;
pub mod run;
pub mod schedule;
pub mod state_dir;

pub use checkpoint::{CheckpointError, ComponentCheckpoint, PendingCheckpoint, RunCheckpoint};
pub use cycle::{CycleMessages, CycleOutput, Executor, ExecutorError};
pub use driver::{Action, DriverError, Outcome, ProtocolDriver};
pub use module::{Body, Inputs, Message, Module, ModuleError};
pub use params::{ParamChange, ParamRejected, ParamRequest, Retuner};
pub use registry::{BuildContext, BuildError, Kind};
pub use report::ReportBuilder;
pub use run::{
    CheckpointHook, Observer, Protocol, RunControl, RunError, RunReport, TrialReport,
    run_controlled, run_graph_in_process, run_in_process, run_in_process_controlled,
};
pub use schedule::{Schedule, ScheduleError};
pub use state_dir::{CheckpointWriter, StateDir};
