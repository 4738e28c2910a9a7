//! Recording runs to MCAP, and reading recordings back.
//!
//! - [`Recorder`]: one channel per key `lida/<run>/<component>/<port>`, JSON messages with a
//!   `jsonschema` schema per message type (generated from the Rust types with schemars), log
//!   and publish times from the virtual clock, per-channel sequence numbers, zstd chunks,
//!   summary and indexes, and a metadata record holding the configs, the seed and the git
//!   revision.
//! - [`BackgroundRecorder`]: the same recorder on a writer thread, for in-process runs.
//! - [`foxglove`]: `foxglove.SceneUpdate` and `foxglove.FrameTransform` channels that draw the
//!   arena, boxes, robot and sensor rays in Foxglove.
//! - [`inspect`]: channels, schemas, counts, time range, sequence gaps and configs of a file.
//! - [`verify`]: rebuilds the agent from the recorded configs, feeds it the recorded frames and
//!   checks every motor command and reward update against the recording.

mod background;
pub mod foxglove;
mod inspect;
mod recorder;
mod schemas;
mod verify;

pub use background::BackgroundRecorder;
pub use inspect::{ChannelReport, Inspection, inspect};
pub use recorder::{RecordError, Recorder, RunInfo};
pub use schemas::schema_for_port;
pub use verify::{Divergence, Verification, verify};
