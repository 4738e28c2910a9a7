//! Runs agents in their world.
//!
//! - [`checkpoint`]: a run's state at the start of a trial (memories, accounting), kept in a
//!   state directory, to resume or rewind a run without changing its result.
//! - [`cycle`]: one cognitive cycle of every agent module, wired in process (the order of
//!   ARCHITECTURE.md's data flow).
//! - [`driver`]: the run protocol as a pure state machine (no world, no transport, no clock)
//!   that every executor drives: in process, the lockstep environment node, free-run.
//! - [`run`]: the paper's protocol (trials × steps, the world reset at each trial, memories
//!   kept), lockstep, with an [`Observer`] for traces and recordings, and its [`RunReport`].
//! - [`state_dir`]: where a run keeps its newest checkpoint, written atomically off the run's
//!   thread.

pub mod checkpoint;
pub mod cycle;
pub mod driver;
pub mod report;
pub mod run;
pub mod state_dir;

pub use checkpoint::{CheckpointError, ComponentCheckpoint, PendingCheckpoint, RunCheckpoint};
pub use cycle::{CognitiveCycle, CycleMessages, CycleOutput};
pub use driver::{Action, DriverError, Outcome, ProtocolDriver};
pub use report::ReportBuilder;
pub use run::{
    CheckpointHook, Observer, Protocol, RunControl, RunError, RunReport, TrialReport,
    run_controlled, run_in_process, run_in_process_controlled,
};
pub use state_dir::{CheckpointWriter, StateDir};
