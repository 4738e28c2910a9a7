//! The transport layer of the distributed runtime. LIDA modules never import this crate:
//! adapters in `lida_node` put them on the bus.
//!
//! - [`keys`]: the key expressions of a run (`lida/<run-id>/<component>/<port>`, liveliness
//!   under `lida/<run-id>/alive/<component>`).
//! - [`session`]: opening Zenoh sessions (embedded router, peers, clients) with multicast
//!   scouting off.
//! - [`codec`]: the wire encoding of messages (JSON, the documented default).
//! - [`frames`]: fixed-size sensor frames over iceoryx2 shared memory.
//! - [`ports`]: bus messages between processes of one host over iceoryx2 shared memory.
//! - [`shm`]: the iceoryx2 plumbing both of those share (configuration, logs, nodes, the
//!   poll-then-wait loop, dead-node cleanup, [`shm::FrameError`]).
//!
//! A run id obeys one rule on both transports: [`keys::check_run_id`].

pub mod codec;
pub mod frames;
pub mod keys;
pub mod ports;
pub mod session;
pub mod shm;

pub use codec::{DecodeError, decode, encode};
pub use session::{Mode, SessionOptions, TransportError, open};
