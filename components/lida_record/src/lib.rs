//! Recording runs to MCAP, and reading recordings back.
//!
//! - [`Recorder`]: one channel per key `lida/<run>/<component>/<port>`, JSON messages with a
//!   `jsonschema` schema per message type (generated from the Rust types with schemars), log
//!   and publish times from the virtual clock, per-channel sequence numbers, zstd chunks,
//!   summary and indexes, and a metadata record holding the configs, the seed and the git
//!   revision.
//! - [`Routes`]: a key decoded once against the run's graph into a [`Route`] (the
//!   environment's frames, substeps and report, a port of the graph, stats, control, another
//!   run's); a channel's schema is its port's type in the graph, an external's its schema file.
//! - [`LiveRecorder`]: the drain loop of `lida record`, fed by a channel of `(key, payload)`
//!   and by shared-memory ports and frames behind [`PortSource`] and [`FrameSource`].
//! - [`BackgroundRecorder`]: the same recorder on a writer thread, for in-process runs.
//! - [`foxglove`]: `foxglove.SceneUpdate` and `foxglove.FrameTransform` channels that draw the
//!   arena, boxes, robot and sensor rays in Foxglove.
//! - [`inspect`]: channels, schemas, counts, time range, sequence gaps and configs of a file.
//! - [`verify`]: rebuilds the agent from the recorded configs, feeds it the recorded frames and
//!   checks every motor command and reward update against the recording.

mod background;
pub mod foxglove;
mod hold;
mod inspect;
mod live;
mod paths;
pub mod readable;
mod recorder;
mod route;
mod schemas;
mod verify;

pub use background::BackgroundRecorder;
pub use inspect::{ChannelReport, Inspection, inspect};
pub use live::{
    DRAIN_PERIOD, FrameSource, LiveError, LiveFrame, LiveRecorder, PortSource, QUIET_AFTER_REPORT,
    RawSubsteps, SourceError,
};
pub use paths::{RecordedPaths, TrialPaths, read_paths};
pub use recorder::{RecordError, Recorder, RunInfo};
pub use route::{PortId, Route, Routes};
pub use schemas::{Drawing, drawing_schema, schema_of};
pub use verify::{Divergence, Verification, verify};
