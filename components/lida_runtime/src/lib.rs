//! Runs agents in their world.
//!
//! - [`cycle`]: one cognitive cycle of every agent module, wired in process (the order of
//!   ARCHITECTURE.md's data flow).
//! - [`driver`]: the run protocol as a pure state machine (no world, no transport, no clock)
//!   that every executor drives: in process, the lockstep environment node, free-run.
//! - [`run`]: the paper's protocol (trials × steps, the world reset at each trial, memories
//!   kept), lockstep, with an [`Observer`] for traces and recordings, and its [`RunReport`].

pub mod cycle;
pub mod driver;
pub mod report;
pub mod run;

pub use cycle::{CognitiveCycle, CycleMessages, CycleOutput};
pub use driver::{Action, DriverError, Outcome, ProtocolDriver};
pub use report::ReportBuilder;
pub use run::{Observer, Protocol, RunError, RunReport, TrialReport, run_in_process};
