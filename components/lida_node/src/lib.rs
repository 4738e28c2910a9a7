//! The distributed runtime: every component its own Zenoh participant, wired by the key
//! expressions of `lida_transport::keys`, running the very module structs of the in-process
//! executor through thin adapters.
//!
//! - [`message`]: the closed enum of bus messages, decoded by the port table's types
//!   (`lida_graph` holds the table and the run's graph).
//! - [`adapters`]: one module of `AgentModules` per component, on the bus.
//! - [`node`]: the lockstep node runner, liveliness, `@describe`; `gate.rs`: which messages
//!   of strangers a node drops (and counts).
//! - [`environment`]: the environment node that owns time and drives the lockstep.
//! - [`policy`]: remote learning-rate policies (Zenoh queries) and live policy switches;
//!   `params.rs`: any instance's live parameters (`lida param set`).
//! - [`metrics`]: a process's per-component metrics, sampled onto the bus once a second.
//! - [`placement`]: which components share a process, and on which host.
//! - [`wiring`]: which messages of a process go over shared memory, which over Zenoh.
//! - [`launcher`]: the embedded router, child processes (local, and over ssh on other hosts),
//!   start, collection, clean stop.
//! - [`shipped`]: the run a node started over ssh is given on its standard input;
//!   [`shipped_external`]: an external component's files, shipped with it;
//!   [`external_node`]: the process that runs an external component on another host.

pub mod adapters;
mod bad_input;
pub mod environment;
pub mod external_node;
pub mod frames;
mod gate;
pub mod launcher;
pub mod message;
pub mod metrics;
pub mod node;
mod params;
pub mod placement;
pub mod policy;
mod presence;
pub mod process;
pub mod progress;
mod reader;
pub mod shipped;
pub mod shipped_external;
pub mod wiring;

pub use lida_graph::ComponentKind;
pub use node::NodeError;
