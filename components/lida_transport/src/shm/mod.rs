//! The iceoryx2 plumbing that [`crate::frames`] and [`crate::ports`] share: the configuration,
//! the log bridge, run-id checks, nodes, event services, backpressure, the poll-then-wait loop
//! and the cleanup of dead nodes.
//!
//! # Configuration and logs
//!
//! Every node and listing gets the iceoryx2 configuration built in code ([`Config::default`]).
//! iceoryx2 still reads its *global* configuration in one place: when it removes a dead node
//! whose details file is gone (it does on every node creation and in [`cleanup_stale`]). Left
//! alone, that first use searches the system for a config file and warns "No config file was
//! loaded" in every process, on every launch while such a node lies around. So before the
//! first node, the global configuration is set to the same defaults, from an empty document
//! (`/dev/null`: iceoryx2 sets its global configuration only from a file, and an empty one is
//! all defaults). Nothing is searched for and nothing is logged.
//!
//! iceoryx2's own log messages are forwarded to `tracing` (target `iceoryx2`) at level `Warn`
//! and above, or the level in the `IOX2_LOG_LEVEL` environment variable.
//!
//! # Resources
//!
//! iceoryx2 keeps its management files under its root path (`/tmp/iceoryx2/` on Linux, a
//! compile-time constant in 0.10, there is no environment variable for it) and the shared
//! memory under `/dev/shm` (`iox2_<hash>_<id>.*` names: service names are hashed, so no file
//! name contains the run id). Everything one side created is removed when it is dropped and the
//! last owner of a service removes the service; the only file that stays is iceoryx2's global
//! management segment (`/dev/shm/iox2_*_node.0_10_0.global_mgmt`, 16 bytes, shared by all runs
//! and created by the first node ever). A process killed with `kill -9` leaves a dead node
//! behind: [`cleanup_stale`] (call it at start) removes it, and creating any node also cleans
//! dead nodes up.

use std::fmt;
use std::sync::{Once, OnceLock};
use std::time::{Duration, Instant};

use iceoryx2::config::Config;
use iceoryx2::node::NodeView;
use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::{BackpressureAction, BackpressureInfo, SendError};
use iceoryx2::prelude::*;

mod error;
mod stale;

pub use error::FrameError;

/// The iceoryx2 service variant used: inter-process, with thread-safe ports (so that the
/// publishers and subscribers of [`crate::frames`] and [`crate::ports`] are `Send` and `Sync`).
pub(crate) type Ipc = ipc_threadsafe::Service;

/// An event service (frames-ready, a component's inbox).
pub(crate) type EventService = iceoryx2::service::port_factory::event::PortFactory<Ipc>;

/// Maximum number of subscribers of one publish-subscribe service (frames or a port).
pub const MAX_SUBSCRIBERS: usize = 4;

/// How long a publisher blocks on a full subscriber buffer (by default) before it returns
/// [`FrameError::Backpressure`].
pub const DEFAULT_BLOCK_TIMEOUT: Duration = Duration::from_secs(30);

/// How long a waiting reader ([`crate::frames::FrameSubscriber::receive_timeout`], a port
/// inbox) polls its buffer (yielding between checks) when it starts waiting and after each
/// wake-up, before it sleeps on its event, unless changed with `set_spin`. Long enough to span
/// the computation a wake-up ahead of a message announces (a physics step, a module's cycle).
pub const DEFAULT_SPIN: Duration = Duration::from_micros(100);

/// How long one kernel wait of [`poll_then_wait`] lasts at most before the buffer is checked
/// again (a safety net; normally the publisher's event wakes it earlier).
const MAX_WAIT_SLICE: Duration = Duration::from_millis(20);

/// The iceoryx2 configuration of every node and listing: the defaults, built in code so that
/// no config file is searched for.
pub(crate) fn iox_config() -> &'static Config {
    static CONFIG: OnceLock<Config> = OnceLock::new();
    CONFIG.get_or_init(Config::default)
}

/// An empty document: iceoryx2 reads it as a configuration of defaults only.
const EMPTY_CONFIG: &[u8] = b"/dev/null";

/// Sets iceoryx2's global configuration to the defaults (see the module docs), unless
/// something set it already; a failure is logged at debug level (iceoryx2 then falls back to
/// its search, as without this).
fn set_global_config() {
    let set = FilePath::new(EMPTY_CONFIG)
        .map_err(|e| format!("{e:?}"))
        .and_then(|path| {
            Config::setup_global_config_from_file(&path).map_err(|e| format!("{e:?}"))
        });
    match set {
        Ok(global) if global == iox_config() => {}
        Ok(_) => tracing::debug!("iceoryx2's global configuration was set elsewhere"),
        Err(e) => tracing::debug!(error = %e, "cannot set iceoryx2's global configuration"),
    }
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

/// Once per process, before the first node: iceoryx2 logs through `tracing`, at `Warn` unless
/// `IOX2_LOG_LEVEL` says otherwise, and its global configuration is the defaults.
fn init_iceoryx2() {
    static INIT: Once = Once::new();
    static LOGGER: TracingLogger = TracingLogger;
    INIT.call_once(|| {
        // false when iceoryx2 already logged with its default logger: keep that one.
        let _ = set_logger(&LOGGER);
        set_log_level_from_env_or(LogLevel::Warn);
        set_global_config();
    });
}

/// What every constructor of a run's iceoryx2 side does first: checks the run id (the rule of
/// [`crate::keys::check_run_id`]) and sets up iceoryx2's logging.
pub(crate) fn enter(run_id: &str) -> Result<(), FrameError> {
    crate::keys::check_run_id(run_id)?;
    init_iceoryx2();
    Ok(())
}

/// A [`FrameError::Setup`]: `what` failed for `service` with iceoryx2's error `e`.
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

/// Opens or creates the event service `event` (frames-ready, an inbox).
pub(crate) fn open_event(
    node: &Node<Ipc>,
    event: &str,
    max_notifiers: usize,
    max_listeners: usize,
) -> Result<EventService, FrameError> {
    let name = ServiceName::new(event).map_err(|e| setup_err(event, "name the service", e))?;
    node.service_builder(&name)
        .event()
        .max_notifiers(max_notifiers)
        .max_listeners(max_listeners)
        .open_or_create()
        .map_err(|e| setup_err(event, "open or create the event service", e))
}

/// The backpressure handler of every publisher: retry (iceoryx2 waits adaptively between
/// tries) until `block_timeout` has passed, then give up on the sample.
pub(crate) fn retry_until(
    block_timeout: Duration,
) -> impl Fn(&BackpressureInfo) -> BackpressureAction + Send + Sync + 'static {
    move |info: &BackpressureInfo| {
        if info.elapsed_time >= block_timeout {
            BackpressureAction::DiscardDataAndFail
        } else {
            BackpressureAction::Retry
        }
    }
}

/// The error of a failed send on `service`: [`FrameError::Backpressure`] when a subscriber
/// stayed full for `block_timeout`, [`FrameError::Send`] otherwise.
pub(crate) fn send_err(service: &str, block_timeout: Duration, e: SendError) -> FrameError {
    match e {
        SendError::UnableToDeliver => FrameError::Backpressure {
            service: service.to_owned(),
            waited: block_timeout,
        },
        e => FrameError::Send {
            service: service.to_owned(),
            detail: format!("{e:?}"),
        },
    }
}

/// Notifies every one of `notifiers`. A lost wake-up costs a waiting reader one wait slice at
/// most, so failures are logged, not returned.
pub(crate) fn notify_all(notifiers: &[Notifier<Ipc>], service: &str) {
    for notifier in notifiers {
        if let Err(e) = notifier.notify() {
            tracing::debug!(service = %service, error = ?e, "wake-up notification failed");
        }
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
            // Woken: what the wake-up announced may still be on its way (a wake-up ahead of a
            // message): poll again for a while.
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
/// It decides for itself which node folders are stale (their process is gone, or they are
/// broken: see `stale`) and removes them; nodes that cannot be removed (another process is
/// cleaning them, they belong to another user or iceoryx2 version) are left alone (logged at
/// debug level: nothing for a user to do). Creating any node also cleans dead nodes.
pub fn cleanup_stale() -> Result<usize, FrameError> {
    init_iceoryx2();
    let mut removed = 0;
    let mut failed = Vec::new();
    Node::<Ipc>::list(iox_config(), |state| {
        if let NodeState::Dead(view) = state {
            let id = format!("{:?}", view.id());
            match view.blocking_remove_stale_resources(Duration::from_millis(500)) {
                Ok(()) => removed += 1,
                Err(e) => failed.push((id, e)),
            }
        }
        CallbackProgression::Continue
    })
    .map_err(|e| FrameError::Cleanup(format!("listing the nodes failed: {e:?}")))?;
    // What iceoryx2 does not remove itself: folders of processes that are gone, and broken
    // ones (see `stale`).
    removed += stale::remove_stale_node_folders(iox_config(), stale::BROKEN_NODE_AGE);
    // Those still there are dead nodes iceoryx2 will not remove for us (another user's,
    // another iceoryx2 version's, or being removed by another process right now): harmless to
    // this run, and nothing a user could safely act on, so they are left alone and logged
    // for debugging only.
    let listed = listed_nodes();
    for (id, e) in failed.into_iter().filter(|(id, _)| listed.contains(id)) {
        tracing::debug!(node = %id, error = ?e, "a dead iceoryx2 node that is not ours to remove: left alone");
    }
    Ok(removed)
}

/// The Debug ids of the nodes listed now.
fn listed_nodes() -> std::collections::BTreeSet<String> {
    let mut listed = std::collections::BTreeSet::new();
    let _ = Node::<Ipc>::list(iox_config(), |state| {
        listed.insert(match &state {
            NodeState::Dead(view) => format!("{:?}", view.id()),
            NodeState::Alive(view) => format!("{:?}", view.id()),
            NodeState::Inaccessible(id) | NodeState::Undefined(id) => format!("{id:?}"),
        });
        CallbackProgression::Continue
    });
    listed
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_global_config_is_set_to_the_defaults_without_a_search() {
        enter("global-config").unwrap();
        assert_eq!(*iox_config(), Config::default());
        // Set already (by `enter`): iceoryx2 hands it back instead of reading this file, which
        // does not exist (an error if the global configuration were still unset).
        let missing = FilePath::new(b"/nonexistent/iceoryx2.toml").unwrap();
        let global = Config::setup_global_config_from_file(&missing).expect("set before");
        assert_eq!(global, iox_config());
        assert_eq!(Config::global_config(), iox_config());
    }

    #[test]
    fn run_ids_are_checked_by_the_one_rule() {
        assert!(enter("run-1_2.3").is_ok());
        for bad in ["", "a/b", "a b", "a*", "x#", "@y", "é", &"x".repeat(201)] {
            let err = enter(bad).unwrap_err();
            assert!(
                matches!(err, FrameError::InvalidRunId { .. }),
                "{bad:?}: {err}"
            );
        }
    }

    #[test]
    fn a_full_subscriber_is_backpressure_other_failures_are_send_errors() {
        let timeout = Duration::from_millis(7);
        let err = send_err("s", timeout, SendError::UnableToDeliver);
        assert!(
            matches!(err, FrameError::Backpressure { waited, .. } if waited == timeout),
            "{err}"
        );
        let err = send_err("s", timeout, SendError::ConnectionCorrupted);
        assert!(matches!(err, FrameError::Send { .. }), "{err}");
    }
}
