//! Which participants of a run this session sees: the liveliness tokens of every component of
//! the graph (and of extra participants such as the recorder), so that a node publishes
//! nothing before every subscriber it should reach is known here.

use crate::node::NodeError;
use crate::wiring::Wiring;
use lida_transport::{TransportError, keys};
use std::time::Duration;
use zenoh::{Session, Wait};

/// Watches the run's liveliness tokens as this session sees them. A node declares its token
/// only after its subscribers, so once this session has seen a component's token it also
/// knows that component's subscriptions: waiting for every token before the first publish
/// means no early message goes to a subscriber not yet known here.
pub(crate) struct Presence {
    seen: std::sync::Arc<std::sync::Mutex<Vec<String>>>,
    _subscriber: zenoh::pubsub::Subscriber<()>,
}

impl Presence {
    pub(crate) fn watch(session: &Session, run: &str) -> Result<Self, TransportError> {
        let seen = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
        let inner = seen.clone();
        let key = keys::alive_all(run);
        let subscriber = session
            .liveliness()
            .declare_subscriber(&key)
            .history(true)
            .callback(move |sample| {
                let name = keys::component_of_alive(sample.key_expr().as_str()).to_owned();
                if let Ok(mut seen) = inner.lock() {
                    match sample.kind() {
                        zenoh::sample::SampleKind::Put => seen.push(name),
                        zenoh::sample::SampleKind::Delete => seen.retain(|n| *n != name),
                    }
                }
            })
            .wait()
            .map_err(|e| TransportError::declare("liveliness subscriber", &key, e))?;
        Ok(Self {
            seen,
            _subscriber: subscriber,
        })
    }

    /// Waits until the token of every component of `wiring`'s graph, and those of `extra`
    /// participants, is visible here.
    pub(crate) fn wait_for_all(
        &self,
        wiring: &Wiring,
        extra: &[String],
        timeout: Duration,
    ) -> Result<(), NodeError> {
        let deadline = std::time::Instant::now() + timeout;
        loop {
            let missing: Vec<&str> = {
                let seen = self.seen.lock().map_err(|_| NodeError::Closed)?;
                wiring
                    .graph
                    .names()
                    .chain(extra.iter().map(String::as_str))
                    .filter(|n| !seen.iter().any(|s| s == n))
                    .collect()
            };
            if missing.is_empty() {
                return Ok(());
            }
            if std::time::Instant::now() > deadline {
                return Err(NodeError::NotVisible {
                    missing: missing.into_iter().map(str::to_owned).collect(),
                });
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }
}
