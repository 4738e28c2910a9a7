//! The launcher's reader of the SMS's outputs over shared memory.

use super::{LaunchError, LaunchEvent};
use crate::node::Reader;
use std::sync::atomic::Ordering;
use std::sync::mpsc;
use std::time::Duration;

/// How often the launcher polls the SMS's outputs in shared memory.
const SMS_POLL: Duration = Duration::from_millis(1);

/// Starts the launcher's reader of the SMS's outputs over shared memory: a thread that drains
/// a polling subscriber every [`SMS_POLL`] into the launcher's events, until it is dropped.
pub(super) fn read_sms_outputs(
    run: &str,
    output: &lida_graph::PortRef,
    tx: mpsc::Sender<LaunchEvent>,
) -> Result<Reader, LaunchError> {
    let port = (output.component.as_str(), output.port.as_str());
    let ports = lida_transport::ports::ShmInbox::open_polling(run, &[port])?;
    Ok(Reader::spawn(move |stop| {
        while !stop.load(Ordering::Relaxed) {
            std::thread::sleep(SMS_POLL);
            let drained = ports.drain(&mut |_, bytes| {
                let _ = tx.send(LaunchEvent::Sms(bytes.to_vec()));
            });
            if let Err(e) = drained {
                tracing::error!("the SMS's outputs over iceoryx2: {e}");
                return;
            }
        }
    }))
}
