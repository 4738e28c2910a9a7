//! A live run's messages read from its iceoryx2 shared memory, for the observers that poll
//! it on a timer rather than take them over Zenoh (`lida record`, the `lida view` of `lida
//! launch --view`): no publisher sends them anything or wakes them, and they take no CPU
//! time from the nodes' pollers as Zenoh deliveries would.

use lida_node::frames::{sensor_frame, substep_message};
use lida_record::{FrameSource, LiveFrame, PortSource, SourceError};
use lida_transport::frames::FLAG_CYCLE;

/// The ports over iceoryx2 shared memory.
pub(crate) struct ShmPorts(pub(crate) lida_transport::ports::ShmInbox);

impl PortSource for ShmPorts {
    fn drain(&mut self, each: &mut dyn FnMut(usize, &[u8])) -> Result<usize, SourceError> {
        self.0
            .drain(&mut |index, payload| each(index, payload))
            .map_err(|e| SourceError(format!("ports over iceoryx2: {e}")))
    }
}

/// The frames over iceoryx2 shared memory.
pub(crate) struct ShmFrames {
    frames: lida_transport::frames::FrameSubscriber,
    run_id: lida_core::RunId,
}

impl ShmFrames {
    /// The frames of run `run_id` read from `frames`.
    pub(crate) fn new(
        frames: lida_transport::frames::FrameSubscriber,
        run_id: lida_core::RunId,
    ) -> Self {
        Self { frames, run_id }
    }
}

impl FrameSource for ShmFrames {
    fn try_next(&mut self) -> Result<Option<LiveFrame>, SourceError> {
        let raw = self
            .frames
            .try_receive()
            .map_err(|e| SourceError(format!("substep frames over iceoryx2: {e}")))?;
        Ok(raw.map(|raw| {
            if raw.flags & FLAG_CYCLE == 0 {
                LiveFrame::Substep(substep_message(&raw, &self.run_id))
            } else {
                // The cycle frame carries every field exactly: its JSON is the bytes the
                // environment puts on Zenoh.
                let frame = sensor_frame(&raw, &self.run_id);
                let json = lida_transport::encode(&frame);
                LiveFrame::Cycle(frame, json)
            }
        }))
    }
}
