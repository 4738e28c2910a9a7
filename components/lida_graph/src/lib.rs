//! The component graph as data.
//!
//! - [`ports`]: the port table: every built-in component kind, its input and output ports
//!   and the message type on each. Everything that wires, decodes, records or describes a
//!   port derives from it.
//! - [`decl`]: a graph file as written (`[[component]]` with a kind, an instance name and
//!   inputs wired as `"<component>/<port>"`; external components with a command and schema
//!   files).
//! - [`graph`]: the resolved graph and its validation ([`Graph::resolve`]): known kinds and
//!   ports, one source per input of the same type, loops only through the environment.
//!
//! Reading files and locating errors by line is `lida_config`'s; this crate is pure.

pub mod decl;
pub mod graph;
pub mod ports;
mod render;
mod write;

pub use decl::{EXTERNAL, GraphDecl};
pub use graph::{External, Graph, Input, Instance, Output, Params, PortRef, PortType, Role};
pub use ports::{ComponentKind, Direction, MessageType, PORTS, PortSpec};
