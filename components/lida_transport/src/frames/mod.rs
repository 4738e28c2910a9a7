//! Fixed-size sensor frames between processes on one host, over iceoryx2 shared memory.
//!
//! The environment process owns one [`FramePublisher`] per run; every process that needs the
//! high-rate sensory stream (perception, loggers, ...) opens a [`FrameSubscriber`]. Both sides
//! use the inter-process (`ipc_threadsafe`) iceoryx2 services
//!
//! - `lida/<run_id>/environment/frames` ([`service_name`]): publish-subscribe of [`RawFrame`],
//! - `lida/<run_id>/environment/frames-ready` ([`ready_event_name`]): an event the publisher
//!   notifies after every frame, so that [`FrameSubscriber::receive_timeout`] sleeps in the
//!   kernel instead of polling (after a 100 µs poll, [`DEFAULT_SPIN`]). The publisher may also
//!   notify it ahead of a frame ([`FramePublisher::wake`]): the subscriber then wakes while
//!   the frame is computed and polls for it.
//!
//! # Delivery guarantees (lockstep)
//!
//! - No safe overflow, publisher history 0, a subscriber buffer of [`SUBSCRIBER_BUFFER`]
//!   frames. When a subscriber's buffer is full, [`FramePublisher::publish`] *blocks* (iceoryx2
//!   retries with an adaptive wait: spin, yield, then short sleeps) until the subscriber has
//!   consumed a frame. Only when a subscriber has not drained anything for the publisher's block
//!   timeout ([`DEFAULT_BLOCK_TIMEOUT`], e.g. because it was killed) does `publish` give up and
//!   return [`FrameError::Backpressure`]: a frame is never dropped silently for a subscriber
//!   that is connected.
//! - Frames published before a subscriber exists are lost (history 0). Call
//!   [`FramePublisher::wait_for_subscribers`] (or poll [`FramePublisher::subscriber_count`])
//!   before publishing the first frame.
//! - Frames still in a subscriber's buffer when the publisher is dropped stay readable only if
//!   that subscriber has *connected* to this publisher, which iceoryx2 does lazily, in the
//!   subscriber's first `try_receive` / `receive_timeout` after the publisher appeared (the
//!   publisher notifies the event on creation to wake waiting subscribers for this). So the
//!   environment must not drop its publisher right after the last frame unless it knows the
//!   subscribers have received a frame from it; in lockstep, the agent's reply to the closing
//!   cycle is that knowledge.
//!
//! # Resources
//!
//! iceoryx2 keeps its management files under its root path (`/tmp/iceoryx2/` on Linux, a
//! compile-time constant in 0.10, there is no environment variable for it) and the shared
//! memory under `/dev/shm` (`iox2_<hash>_<id>.*` names: service names are hashed, so no file
//! name contains the run id). Everything one side created is removed when it is dropped and the
//! last owner of a service removes the service; the only file that stays is iceoryx2's global
//! management segment (`/dev/shm/iox2_*_node.0_10_0.global_mgmt`, 16 bytes, shared by all runs
//! and created by the first node ever). A process killed with
//! `kill -9` leaves a dead node behind: [`cleanup_stale`] (call it at start) removes it, and
//! creating any node also cleans dead nodes up.
//!
//! The iceoryx2 configuration is built in code (so no "no config file" warning is printed) and
//! iceoryx2's own log messages are forwarded to `tracing` (target `iceoryx2`) at level `Warn`
//! and above, or the level in the `IOX2_LOG_LEVEL` environment variable.
//!
//! Across hosts the frame travels over Zenoh as bytes: [`RawFrame::to_bytes`] /
//! [`RawFrame::from_bytes`].

use std::fmt;
use std::sync::{Once, OnceLock};
use std::time::{Duration, Instant};

use iceoryx2::config::Config;
use iceoryx2::node::NodeView;
use iceoryx2::port::BackpressureAction;
use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe;

/// The iceoryx2 service variant used: inter-process, with thread-safe ports (so that
/// [`FramePublisher`] and [`FrameSubscriber`] are `Send` and `Sync`).
pub(crate) type Ipc = ipc_threadsafe::Service;

mod error;
mod raw;

pub use error::FrameError;
pub use raw::*;

/// Depth of every subscriber's buffer, in frames.
pub const SUBSCRIBER_BUFFER: usize = 4096;
/// Maximum number of subscribers of one run's frame service.
pub const MAX_SUBSCRIBERS: usize = 4;
/// How long [`FramePublisher::publish`] blocks on a full subscriber buffer (by default) before
/// it returns [`FrameError::Backpressure`].
pub const DEFAULT_BLOCK_TIMEOUT: Duration = Duration::from_secs(30);

/// How long [`FrameSubscriber::receive_timeout`] (and a port inbox) polls the buffer
/// (yielding between checks) when it starts waiting and after each wake-up, before it sleeps
/// on its event, unless changed with [`FrameSubscriber::set_spin`]. Long enough to span the
/// computation a [`FramePublisher::wake`] announces (a physics step, a module's cycle).
pub const DEFAULT_SPIN: Duration = Duration::from_micros(100);

/// How long one kernel wait in [`FrameSubscriber::receive_timeout`] lasts at most before the
/// buffer is checked again (a safety net; normally the publisher's event wakes it earlier).
const MAX_WAIT_SLICE: Duration = Duration::from_millis(20);
/// Longest run id accepted: the longest service name must fit iceoryx2's 255 characters.
const MAX_RUN_ID_LEN: usize = 200;

/// The iceoryx2 service name for a run: `lida/<run_id>/environment/frames`.
pub fn service_name(run_id: &str) -> String {
    format!("lida/{run_id}/environment/frames")
}

/// The iceoryx2 event service the publisher notifies after each frame:
/// `lida/<run_id>/environment/frames-ready`.
pub fn ready_event_name(run_id: &str) -> String {
    format!("lida/{run_id}/environment/frames-ready")
}

/// The iceoryx2 configuration used by this module: the defaults, built in code so that no
/// config file is searched for (and no warning about a missing one is logged).
pub(crate) fn iox_config() -> &'static Config {
    static CONFIG: OnceLock<Config> = OnceLock::new();
    CONFIG.get_or_init(Config::default)
}

/// Routes iceoryx2's log messages to `tracing`.
struct TracingLogger;

impl iceoryx2_log::Log for TracingLogger {
    fn log(&self, log_level: LogLevel, origin: fmt::Arguments, formatted_message: fmt::Arguments) {
        match log_level {
            LogLevel::Trace => {
                tracing::trace!(target: "iceoryx2", origin = %origin, "{formatted_message}")
            }
            LogLevel::Debug => {
                tracing::debug!(target: "iceoryx2", origin = %origin, "{formatted_message}")
            }
            LogLevel::Info => {
                tracing::info!(target: "iceoryx2", origin = %origin, "{formatted_message}")
            }
            LogLevel::Warn => {
                tracing::warn!(target: "iceoryx2", origin = %origin, "{formatted_message}")
            }
            LogLevel::Error | LogLevel::Fatal => {
                tracing::error!(target: "iceoryx2", origin = %origin, "{formatted_message}")
            }
        }
    }
}

/// Once per process: iceoryx2 logs through `tracing`, at `Warn` unless `IOX2_LOG_LEVEL` says
/// otherwise.
pub(crate) fn init_iceoryx2() {
    static INIT: Once = Once::new();
    static LOGGER: TracingLogger = TracingLogger;
    INIT.call_once(|| {
        // false when iceoryx2 already logged with its default logger: keep that one.
        let _ = set_logger(&LOGGER);
        set_log_level_from_env_or(LogLevel::Warn);
    });
}

pub(crate) fn check_run_id(run_id: &str) -> Result<(), FrameError> {
    let reject = |reason| {
        Err(FrameError::InvalidRunId {
            run_id: run_id.to_owned(),
            reason,
        })
    };
    if run_id.is_empty() {
        return reject("it is empty");
    }
    if run_id.len() > MAX_RUN_ID_LEN {
        return reject("it is longer than 200 bytes");
    }
    if !run_id.bytes().all(|c| c.is_ascii_graphic() && c != b'/') {
        return reject("only printable ASCII without '/' or spaces is allowed");
    }
    Ok(())
}

pub(crate) fn setup_err(service: &str, what: &'static str, e: impl fmt::Debug) -> FrameError {
    FrameError::Setup {
        service: service.to_owned(),
        what,
        detail: format!("{e:?}"),
    }
}

/// A node named `<prefix>-<run_id>` (cut to iceoryx2's 128 characters), without signal
/// handlers (the process handles its own signals).
pub(crate) fn create_node(
    prefix: &str,
    run_id: &str,
    service: &str,
) -> Result<Node<Ipc>, FrameError> {
    let mut name = format!("{prefix}-{run_id}");
    name.truncate(NodeName::max_len());
    let name = NodeName::new(&name).map_err(|e| setup_err(service, "name the node", e))?;
    NodeBuilder::new()
        .name(&name)
        .config(iox_config())
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<Ipc>()
        .map_err(|e| setup_err(service, "create the iceoryx2 node", e))
}

type FrameService = publish_subscribe::PortFactory<Ipc, RawFrame, ()>;
type ReadyService = iceoryx2::service::port_factory::event::PortFactory<Ipc>;

/// Opens or creates the frame service with the settings both sides must agree on.
fn open_frame_service(node: &Node<Ipc>, service: &str) -> Result<FrameService, FrameError> {
    let name = ServiceName::new(service).map_err(|e| setup_err(service, "name the service", e))?;
    node.service_builder(&name)
        .publish_subscribe::<RawFrame>()
        .enable_safe_overflow(false)
        .history_size(0)
        .subscriber_max_buffer_size(SUBSCRIBER_BUFFER)
        .subscriber_max_borrowed_samples(2)
        .max_publishers(1)
        .max_subscribers(MAX_SUBSCRIBERS)
        .open_or_create()
        .map_err(|e| setup_err(service, "open or create the publish-subscribe service", e))
}

/// Opens or creates the frames-ready event service.
fn open_ready_service(node: &Node<Ipc>, event: &str) -> Result<ReadyService, FrameError> {
    let name = ServiceName::new(event).map_err(|e| setup_err(event, "name the service", e))?;
    node.service_builder(&name)
        .event()
        .max_notifiers(2)
        .max_listeners(MAX_SUBSCRIBERS + 2)
        .open_or_create()
        .map_err(|e| setup_err(event, "open or create the event service", e))
}

/// The publishing side: one per run, in the environment process.
///
/// Dropping it removes its port and node; the services go when their last user is dropped.
pub struct FramePublisher {
    // Fields drop in order: ports first, then services, then the node.
    publisher: Publisher<Ipc, RawFrame, ()>,
    notifier: Notifier<Ipc>,
    frames: FrameService,
    _ready: ReadyService,
    _node: Node<Ipc>,
    service: String,
    block_timeout: Duration,
}

impl fmt::Debug for FramePublisher {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("FramePublisher")
            .field("service", &self.service)
            .field("block_timeout", &self.block_timeout)
            .finish_non_exhaustive()
    }
}

impl FramePublisher {
    /// Creates (or opens, if a subscriber came first) the run's frame service and its publisher,
    /// blocking at most [`DEFAULT_BLOCK_TIMEOUT`] on a full subscriber buffer.
    pub fn create(run_id: &str) -> Result<Self, FrameError> {
        Self::create_with_block_timeout(run_id, DEFAULT_BLOCK_TIMEOUT)
    }

    /// As [`FramePublisher::create`], with the time [`FramePublisher::publish`] may block on a
    /// full subscriber buffer before it returns [`FrameError::Backpressure`].
    pub fn create_with_block_timeout(
        run_id: &str,
        block_timeout: Duration,
    ) -> Result<Self, FrameError> {
        check_run_id(run_id)?;
        init_iceoryx2();
        let service = service_name(run_id);
        let node = create_node("lida-frames-pub", run_id, &service)?;
        let frames = open_frame_service(&node, &service)?;
        let ready = open_ready_service(&node, &ready_event_name(run_id))?;
        let notifier = ready
            .notifier_builder()
            .create()
            .map_err(|e| setup_err(&service, "create the frames-ready notifier", e))?;
        let publisher = frames
            .publisher_builder()
            .backpressure_strategy(BackpressureStrategy::RetryUntilDelivered)
            .set_backpressure_handler(move |info: &iceoryx2::port::BackpressureInfo| {
                if info.elapsed_time >= block_timeout {
                    BackpressureAction::DiscardDataAndFail
                } else {
                    BackpressureAction::Retry
                }
            })
            .create()
            .map_err(|e| setup_err(&service, "create the publisher", e))?;
        // Wake subscribers already waiting, so that they connect to the new publisher at once.
        if let Err(e) = notifier.notify() {
            tracing::debug!(service = %service, error = ?e, "frames-ready notification failed");
        }
        Ok(Self {
            publisher,
            notifier,
            frames,
            _ready: ready,
            _node: node,
            service,
            block_timeout,
        })
    }

    /// The iceoryx2 service name frames are published on.
    pub fn service(&self) -> &str {
        &self.service
    }

    /// Number of subscribers currently registered with the service (including ones of dead
    /// processes not yet cleaned up).
    pub fn subscriber_count(&self) -> usize {
        self.frames.dynamic_config().number_of_subscribers()
    }

    /// Waits (sleeping, 50 µs growing to 2 ms between checks) until at least `n` subscribers are
    /// connected, so that the next frame reaches them. Errs with
    /// [`FrameError::NoSubscribers`] after `timeout`.
    pub fn wait_for_subscribers(&self, n: usize, timeout: Duration) -> Result<(), FrameError> {
        let start = Instant::now();
        let mut pause = Duration::from_micros(50);
        loop {
            let found = self.subscriber_count();
            if found >= n {
                return Ok(());
            }
            let waited = start.elapsed();
            if waited >= timeout {
                return Err(FrameError::NoSubscribers {
                    service: self.service.clone(),
                    wanted: n,
                    found,
                    waited,
                });
            }
            std::thread::sleep(pause.min(timeout - waited));
            pause = (pause * 2).min(Duration::from_millis(2));
        }
    }

    /// Wakes the subscribers without a frame, so that they poll (see
    /// [`FrameSubscriber::receive_timeout`]) when the next frame comes: call it when one is
    /// about to be computed, and the subscriber's wake-up overlaps the computation.
    pub fn wake(&self) {
        if let Err(e) = self.notifier.notify() {
            tracing::debug!(service = %self.service, error = ?e, "frames-ready notification failed");
        }
    }

    /// Publishes one frame to every connected subscriber, then notifies the frames-ready event.
    ///
    /// Blocks while a subscriber's buffer is full; errs with [`FrameError::Backpressure`] if
    /// that lasts the whole block timeout. Frames published while no subscriber exists are
    /// lost.
    pub fn publish(&self, frame: &RawFrame) -> Result<(), FrameError> {
        match self.publisher.send_copy(*frame) {
            Ok(_) => {}
            Err(iceoryx2::port::SendError::UnableToDeliver) => {
                return Err(FrameError::Backpressure {
                    service: self.service.clone(),
                    waited: self.block_timeout,
                });
            }
            Err(e) => {
                return Err(FrameError::Send {
                    service: self.service.clone(),
                    detail: format!("{e:?}"),
                });
            }
        }
        // The frame is delivered; a failed wake-up only delays a waiting subscriber by at most
        // one wait slice, so it is logged, not returned (the caller must not publish again).
        if let Err(e) = self.notifier.notify() {
            tracing::debug!(service = %self.service, error = ?e, "frames-ready notification failed");
        }
        Ok(())
    }
}

/// The receiving side: opens (or creates, if it comes first) the run's frame service.
pub struct FrameSubscriber {
    // Fields drop in order: ports first, then services, then the node.
    subscriber: Subscriber<Ipc, RawFrame, ()>,
    /// `None` for a polling subscriber: the publisher then has no one to wake for it.
    listener: Option<Listener<Ipc>>,
    frames: FrameService,
    _ready: ReadyService,
    _node: Node<Ipc>,
    service: String,
    spin: Duration,
}

impl fmt::Debug for FrameSubscriber {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("FrameSubscriber")
            .field("service", &self.service)
            .field("spin", &self.spin)
            .finish_non_exhaustive()
    }
}

impl FrameSubscriber {
    /// Opens or creates the run's frame service and subscribes with a buffer of
    /// [`SUBSCRIBER_BUFFER`] frames. The frames-ready listener is created first, so once the
    /// publisher sees this subscriber, its notifications reach it too.
    pub fn open(run_id: &str) -> Result<Self, FrameError> {
        Self::open_with(run_id, true)
    }

    /// Like [`FrameSubscriber::open`], for a reader that only polls ([`FrameSubscriber::try_receive`]
    /// on its own timer, e.g. a recorder): no frames-ready listener, so the publisher wakes no
    /// one for it, and [`FrameSubscriber::receive_timeout`] sleeps 1 ms between checks.
    pub fn open_polling(run_id: &str) -> Result<Self, FrameError> {
        Self::open_with(run_id, false)
    }

    fn open_with(run_id: &str, listen: bool) -> Result<Self, FrameError> {
        check_run_id(run_id)?;
        init_iceoryx2();
        let service = service_name(run_id);
        let node = create_node("lida-frames-sub", run_id, &service)?;
        let ready = open_ready_service(&node, &ready_event_name(run_id))?;
        let listener = if listen {
            Some(
                ready
                    .listener_builder()
                    .create()
                    .map_err(|e| setup_err(&service, "create the frames-ready listener", e))?,
            )
        } else {
            None
        };
        let frames = open_frame_service(&node, &service)?;
        let subscriber = frames
            .subscriber_builder()
            .buffer_size(SUBSCRIBER_BUFFER)
            .create()
            .map_err(|e| setup_err(&service, "create the subscriber", e))?;
        Ok(Self {
            subscriber,
            listener,
            frames,
            _ready: ready,
            _node: node,
            service,
            spin: DEFAULT_SPIN,
        })
    }

    /// The iceoryx2 service name frames are received from.
    pub fn service(&self) -> &str {
        &self.service
    }

    /// Number of publishers registered with the service (0 before the environment has created
    /// its publisher or after it has gone).
    pub fn publisher_count(&self) -> usize {
        self.frames.dynamic_config().number_of_publishers()
    }

    /// The oldest frame not yet received, if any; never blocks.
    pub fn try_receive(&self) -> Result<Option<RawFrame>, FrameError> {
        match self.subscriber.receive() {
            Ok(Some(sample)) => Ok(Some(*sample)),
            Ok(None) => Ok(None),
            Err(e) => Err(FrameError::Receive {
                service: self.service.clone(),
                detail: format!("{e:?}"),
            }),
        }
    }

    /// Sets how long [`FrameSubscriber::receive_timeout`] polls (yielding the CPU between
    /// checks), when it starts waiting and after each wake-up, before it sleeps on the event;
    /// [`DEFAULT_SPIN`] unless set. `Duration::ZERO` sleeps at once (a higher one-way latency:
    /// every frame then costs a wake-up; docs/performance.md).
    pub fn set_spin(&mut self, spin: Duration) {
        self.spin = spin;
    }

    /// Blocks until a frame arrives or `timeout` passes (`Ok(None)`).
    ///
    /// Waiting is event-driven, after a short poll: for the first [`DEFAULT_SPIN`] (100 µs,
    /// see [`FrameSubscriber::set_spin`]) the buffer is polled with `yield_now` between checks,
    /// which catches, with no wake-up, a frame that follows quickly in lockstep; then it sleeps
    /// in the kernel on the frames-ready event (a unix datagram socket), which the publisher
    /// notifies after each frame (and ahead of one, [`FramePublisher::wake`]); after each
    /// wake-up it polls again for as long. Each sleep lasts at most 20 ms, after which the
    /// buffer is checked again anyway.
    pub fn receive_timeout(&self, timeout: Duration) -> Result<Option<RawFrame>, FrameError> {
        poll_then_wait(
            self.spin,
            timeout,
            self.listener.as_ref(),
            &self.service,
            || self.try_receive(),
        )
    }
}

/// Calls `ready` until it yields something or `timeout` passes (`Ok(None)`): first polling,
/// with `yield_now` between calls, for `spin`; then sleeping on `listener`'s event (without
/// one, 1 ms at a time) between calls, at most [`MAX_WAIT_SLICE`] at a time, polling for
/// `spin` again after each wake-up. `service` names the waiting side in errors.
pub(crate) fn poll_then_wait<T>(
    spin: Duration,
    timeout: Duration,
    listener: Option<&Listener<Ipc>>,
    service: &str,
    mut ready: impl FnMut() -> Result<Option<T>, FrameError>,
) -> Result<Option<T>, FrameError> {
    let start = Instant::now();
    let mut spin_until = start + spin.min(timeout);
    loop {
        if let Some(found) = ready()? {
            return Ok(Some(found));
        }
        let now = Instant::now();
        let elapsed = now - start;
        if elapsed >= timeout {
            return Ok(None);
        }
        if now < spin_until {
            std::thread::yield_now();
            continue;
        }
        let slice = (timeout - elapsed).min(MAX_WAIT_SLICE);
        let Some(listener) = listener else {
            std::thread::sleep(slice.min(Duration::from_millis(1)));
            continue;
        };
        match listener.timed_wait(|_| {}, slice) {
            // Woken: what the wake-up announced may still be on its way (see
            // `FramePublisher::wake`): poll again for a while.
            Ok(n) if n > 0 => spin_until = Instant::now() + spin,
            Ok(_) | Err(ListenerWaitError::InterruptSignal) => {}
            Err(e) => {
                return Err(FrameError::Receive {
                    service: service.to_owned(),
                    detail: format!("waiting on its event failed: {e:?}"),
                });
            }
        }
    }
}

/// Removes the iceoryx2 resources of dead nodes (stale shared memory and files left by a killed
/// run) and returns how many dead nodes were removed. Call it at start.
///
/// Nodes that cannot be removed (another process is cleaning them, they belong to another user
/// or iceoryx2 version) are skipped with a warning; creating any node also cleans dead nodes.
pub fn cleanup_stale() -> Result<usize, FrameError> {
    init_iceoryx2();
    let mut removed = 0;
    Node::<Ipc>::list(iox_config(), |state| {
        if let NodeState::Dead(view) = state {
            let id = format!("{:?}", view.id());
            match view.blocking_remove_stale_resources(Duration::from_millis(500)) {
                Ok(()) => removed += 1,
                Err(e) => {
                    tracing::warn!(node = %id, error = ?e, "cannot remove dead iceoryx2 node")
                }
            }
        }
        CallbackProgression::Continue
    })
    .map_err(|e| FrameError::Cleanup(format!("listing the nodes failed: {e:?}")))?;
    Ok(removed)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assert_send_sync<T: Send + Sync>() {}

    #[test]
    fn ports_are_send_and_sync() {
        assert_send_sync::<FramePublisher>();
        assert_send_sync::<FrameSubscriber>();
    }

    #[test]
    fn type_name_matches() {
        assert_eq!(
            unsafe { <RawFrame as ZeroCopySend>::type_name() },
            "lida_transport::frames::RawFrame.v1"
        );
    }

    #[test]
    fn run_ids_are_checked() {
        assert!(check_run_id("run-1_2.3").is_ok());
        assert!(check_run_id("").is_err());
        assert!(check_run_id("a/b").is_err());
        assert!(check_run_id("a b").is_err());
        assert!(check_run_id(&"x".repeat(201)).is_err());
    }
}
