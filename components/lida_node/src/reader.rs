//! Threads that feed a component's shared-memory inputs to its sink: Sensory Memory's frames
//! over iceoryx2, or a component's inbox of ports on this host.

use crate::frames::sensor_frame;
use crate::message::Body;
use crate::node::{Event, NodeError, Sink, input_type, key_of};
use crate::wiring::Wiring;
use lida_graph::{Instance, MessageType};
use lida_transport::ports::ShmInbox;
use std::sync::mpsc;
use std::time::Duration;

/// A thread feeding a component's shared-memory inputs to its sink: Sensory Memory's frames
/// or a component's inbox. Dropping it stops and joins the thread.
pub(crate) struct Reader {
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Reader {
    /// Runs `body` on a thread until the reader is dropped: `body` should return once its
    /// flag is set.
    pub(crate) fn spawn(
        body: impl FnOnce(&std::sync::atomic::AtomicBool) + Send + 'static,
    ) -> Self {
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let flag = stop.clone();
        let thread = std::thread::spawn(move || body(&flag));
        Self {
            stop,
            thread: Some(thread),
        }
    }

    /// Sensory Memory's frames over iceoryx2: cycle frames become input 0, substep frames are
    /// counted; a receive error goes to `failed`.
    pub(crate) fn frames(
        run: &str,
        sink: Sink,
        spin: Duration,
        failed: mpsc::Sender<Event>,
    ) -> Result<Self, NodeError> {
        use lida_transport::frames::{FLAG_CYCLE, FrameSubscriber};
        let mut subscriber = FrameSubscriber::open(run)?;
        subscriber.set_spin(spin);
        let run_id = lida_core::RunId::new(run);
        Ok(Self::spawn(move |stop| {
            let mut substeps = 0u64;
            while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                match subscriber.receive_timeout(Duration::from_millis(50)) {
                    Ok(Some(raw)) if raw.flags & FLAG_CYCLE != 0 => {
                        sink(0, sensor_frame(&raw, &run_id).map(Body::Frame))
                    }
                    Ok(Some(_)) => substeps += 1,
                    Ok(None) => {}
                    Err(e) => {
                        // The node fails (and the launcher names it) rather than wait forever.
                        let _ = failed.send(Event::Failed(e.into()));
                        break;
                    }
                }
            }
            tracing::info!("sensory_memory: {substeps} substep frames over iceoryx2");
        }))
    }

    /// `instance`'s inputs that `wiring` puts on shared memory, from its inbox; `None` if it
    /// has none. Opened here, before the component announces itself, so no message misses it.
    pub(crate) fn inbox(
        run: &str,
        instance: &Instance,
        wiring: &Wiring,
        sink: Sink,
        failed: mpsc::Sender<Event>,
    ) -> Result<Option<Self>, NodeError> {
        let shm: Vec<(usize, &lida_graph::Input)> = instance
            .inputs
            .iter()
            .enumerate()
            .filter(|(_, input)| wiring.over_shm(&input.from))
            .collect();
        if shm.is_empty() {
            return Ok(None);
        }
        let ports: Vec<(&str, &str)> = shm
            .iter()
            .map(|(_, i)| (i.from.component.as_str(), i.from.port.as_str()))
            .collect();
        let mut inbox = ShmInbox::open(run, &instance.name, &ports)?;
        inbox.set_spin(wiring.spin);
        // (input index, its type, its key) per inbox port.
        let routes: Vec<(usize, MessageType, String)> = shm
            .iter()
            .map(|&(index, i)| (index, input_type(&i.message), key_of(run, &i.from)))
            .collect();
        Ok(Some(Self::spawn(move |stop| {
            let mut each = |j: usize, bytes: &[u8]| {
                let (index, message, key) = &routes[j];
                match crate::message::decode(*message, key, bytes) {
                    Ok(message) => sink(*index, message),
                    Err(e) => tracing::error!("dropped a message: {e}"),
                }
            };
            while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                if let Err(e) = inbox.receive_timeout(Duration::from_millis(50), &mut each) {
                    let _ = failed.send(Event::Failed(e.into()));
                    return;
                }
            }
        })))
    }
}

impl Drop for Reader {
    fn drop(&mut self) {
        self.stop.store(true, std::sync::atomic::Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
