//! The launcher's reader of the SMS's outputs over shared memory.

use super::{Event, LaunchError};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Duration;

/// How often the launcher polls the SMS's outputs in shared memory.
const SMS_POLL: Duration = Duration::from_millis(1);

/// The launcher's reader of the SMS's outputs over shared memory: a thread that drains a
/// polling subscriber every [`SMS_POLL`] into the launcher's events. Dropping it stops it.
pub(super) struct SmsReader {
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl SmsReader {
    pub(super) fn start(run: &str, tx: mpsc::Sender<Event>) -> Result<Self, LaunchError> {
        let ports = lida_transport::ports::ShmInbox::open_polling(run, &[("sms", "output")])?;
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let thread = std::thread::spawn(move || {
            while !flag.load(Ordering::Relaxed) {
                std::thread::sleep(SMS_POLL);
                let drained = ports.drain(&mut |_, bytes| {
                    let _ = tx.send(Event::Sms(bytes.to_vec()));
                });
                if let Err(e) = drained {
                    tracing::error!("the SMS's outputs over iceoryx2: {e}");
                    return;
                }
            }
        });
        Ok(Self {
            stop,
            thread: Some(thread),
        })
    }
}

impl Drop for SmsReader {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
