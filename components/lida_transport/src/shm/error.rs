//! Errors of the iceoryx2 transport (frames and ports).

use std::time::Duration;

/// Errors of the iceoryx2 transport (frames and ports). Messages name the service concerned.
#[derive(Debug, thiserror::Error)]
pub enum FrameError {
    /// The run id breaks [`crate::keys::check_run_id`]'s rule.
    #[error("invalid run id {run_id:?}: {reason}")]
    InvalidRunId {
        /// The rejected run id.
        run_id: String,
        /// Why it was rejected.
        reason: String,
    },
    /// Creating a node, service or port failed.
    #[error("cannot {what} for iceoryx2 service \"{service}\": {detail}")]
    Setup {
        /// The service (or node) concerned.
        service: String,
        /// What was being done, e.g. "create the publisher".
        what: &'static str,
        /// The iceoryx2 error.
        detail: String,
    },
    /// A subscriber's buffer stayed full for the whole block timeout; the frame was not
    /// delivered to that subscriber (it is probably dead or stuck).
    #[error(
        "a subscriber of iceoryx2 service \"{service}\" did not consume anything within \
         {waited:?} (its buffer full); the sample was not delivered to it"
    )]
    Backpressure {
        /// The frame service.
        service: String,
        /// The block timeout that passed.
        waited: Duration,
    },
    /// Sending failed for another reason.
    #[error("cannot publish on iceoryx2 service \"{service}\": {detail}")]
    Send {
        /// The frame service.
        service: String,
        /// The iceoryx2 error.
        detail: String,
    },
    /// Receiving or waiting failed.
    #[error("cannot receive from iceoryx2 service \"{service}\": {detail}")]
    Receive {
        /// The frame service.
        service: String,
        /// The iceoryx2 error.
        detail: String,
    },
    /// [`crate::frames::FramePublisher::wait_for_subscribers`] timed out.
    #[error(
        "iceoryx2 service \"{service}\": only {found} of {wanted} subscriber(s) connected \
         after {waited:?}"
    )]
    NoSubscribers {
        /// The frame service.
        service: String,
        /// Subscribers asked for.
        wanted: usize,
        /// Subscribers present at the timeout.
        found: usize,
        /// How long it waited.
        waited: Duration,
    },
    /// Listing the iceoryx2 nodes (to clean up dead ones) failed.
    #[error("cannot clean up stale iceoryx2 resources: {0}")]
    Cleanup(String),
    /// [`crate::frames::RawFrame::from_bytes`] got input that is not a frame.
    #[error("cannot decode RawFrame: {0}")]
    Decode(String),
}

impl From<crate::keys::InvalidRunId> for FrameError {
    fn from(e: crate::keys::InvalidRunId) -> Self {
        Self::InvalidRunId {
            run_id: e.run_id,
            reason: e.reason,
        }
    }
}
