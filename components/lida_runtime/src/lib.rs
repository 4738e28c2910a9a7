//! Runs agents in their world.
//!
//! - [`cycle`]: one cognitive cycle of every agent module, wired in process (the order of
//!   ARCHITECTURE.md's data flow).
//! - [`run`]: the paper's protocol (trials × steps, the world reset at each trial, memories
//!   kept), lockstep, with an [`Observer`] for traces and recordings, and its [`RunReport`].

pub mod cycle;
pub mod report;
pub mod run;

pub use cycle::{CognitiveCycle, CycleMessages, CycleOutput};
pub use report::ReportBuilder;
pub use run::{Observer, Protocol, RunError, RunReport, TrialReport, run_in_process};
