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
//! - [`foxglove`]: `foxglove.SceneUpdate` and `foxglove.FrameTransform` (the Foxglove SDK's
//!   messages) that draw the arena, boxes, robot and sensor rays in Foxglove.
//! - [`view`]: the [`Drawer`], the one mapping from a run's messages to what Foxglove is
//!   shown (scene, transform, per-FSM rewards and β, trial ends, the policy in force), written
//!   by the recorder and served live by `lida view`.
//! - [`serve`]: the live viewer, a Foxglove WebSocket server fed the [`Drawer`]'s channels
//!   on a thread of its own, never making the run wait.
//! - [`playback`]: a recording's Foxglove channels played back interactively (play, pause,
//!   seek, speed from the Foxglove app) on the recording's virtual time.
//! - [`inspect`]: channels, schemas, counts, time range, sequence gaps and configs of a file.
//! - [`verify`]: rebuilds the agent from the recorded configs, feeds it the recorded frames and
//!   checks every motor command and reward update against the recording.

mod background;
pub mod foxglove;
mod hold;
mod inspect;
mod live;
mod metrics_summary;
mod paths;
pub mod playback;
pub mod readable;
mod recorder;
mod route;
mod schemas;
pub mod serve;
mod verify;
pub mod view;

pub use background::BackgroundRecorder;
pub use inspect::{ChannelReport, Inspection, inspect};
pub use live::{
    DRAIN_PERIOD, FrameSource, LiveError, LiveFrame, LiveRecorder, PortSource, QUIET_AFTER_REPORT,
    RawSubsteps, SourceError,
};
pub use metrics_summary::MetricsSummary;
pub use paths::{RecordedPaths, TrialPaths, read_paths};
pub use recorder::{RecordError, Recorder, RunInfo};
pub use route::{PortId, Route, Routes};
pub use schemas::schema_of;
pub use serve::{Feed, FeedSender, Offers, ViewError, ViewFeed, ViewServer};
pub use verify::{Divergence, Verification, verify};
pub use view::{Drawer, Emit, ViewChannel};
