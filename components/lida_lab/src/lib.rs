//! The policy lab: `lida lab TASK.toml`. The SMS's own learning-rate policies (built-ins,
//! Rhai scripts, remote servers: whatever the registry builds), driven through the SMS's own
//! interface (`UpdateContext`, the β check), on the tasks a memory of errors or a step-size
//! rule was made for, with a fair tuning protocol, into a `results.sqlite` that `lida report`
//! reads.
//!
//! - [`spec`]: the task file; [`plan`]: its conditions, grids and cells, checked.
//! - [`tasks`]: Herzfeld's z-switching task, the drifting bandit, Sutton 1992's tracking task.
//! - [`learner`]: one policy instance with the SMS's memories and check.
//! - [`signs`]: P(same sign), the lag-1 sign correlation, t's drift.
//! - [`select`]: the choice of settings on the tuning seeds (per condition, shared).
//! - [`run`]: both phases in parallel, resumable; [`db`]: the database.

// Config errors happen once, at start-up, and carry file, line and field.
#![allow(clippy::result_large_err)]

pub mod db;
pub mod learner;
pub mod plan;
pub mod run;
pub mod select;
pub mod signs;
pub mod spec;
pub mod tasks;

pub use db::{LabDb, LabDbError};
pub use plan::{Cell, Plan};
pub use run::{Phase, Progress, Summary};
pub use select::{Choice, Mode};
pub use spec::LabFile;
pub use tasks::{Condition, Metric, Outcome, TaskSpec};
