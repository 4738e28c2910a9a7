//! The SMS node's learning-rate policies on the bus: the server a `remote` policy asks (a Zenoh
//! query on `lida/<run>/policy/<fsm>`), and live policy switches (`lida policy set` publishes
//! a [`SwitchRequest`] on `lida/<run>/<sms>/learning_rate`; the SMS reports each switch it
//! applied on `.../learning_rate/applied`, with the stamp it took effect at, and each it
//! refused on `.../learning_rate/rejected`).

use lida_sms::policy::PolicyServer;
use lida_sms::{PolicyRegistry, SwitchRequest};
use lida_transport::{Mode, SessionOptions, TransportError, keys};
use std::sync::{Arc, OnceLock, mpsc};
use std::time::Duration;
use zenoh::query::ConsolidationMode;
use zenoh::{Session, Wait};

/// The component under whose keys policy servers answer: `lida/<run>/policy/<fsm>`.
pub const POLICY_COMPONENT: &str = "policy";
pub use lida_graph::ports::{APPLIED_PORT, REJECTED_PORT, SWITCH_PORT};

/// The key a policy server for `fsm` answers on.
pub fn policy_key(run: &str, fsm: &str) -> String {
    keys::data(run, POLICY_COMPONENT, fsm)
}

/// A remote policy's server, reached by Zenoh queries over a session of its own: the SMS asks
/// from inside a subscriber's callback, which must not wait on a reply that the same session
/// would have to deliver. The session opens at the first query.
#[derive(Debug)]
pub struct ZenohPolicyServer {
    run: String,
    options: SessionOptions,
    session: OnceLock<Result<Session, String>>,
}

impl ZenohPolicyServer {
    /// The servers of run `run`, reached with a client session to the endpoints (and config
    /// file) of `options`. A client, not a peer: it talks to the router alone and joins no
    /// peer-to-peer routing (zenoh 1.10's peer routing trips a debug assertion, "Undefined
    /// face context", when a peer joins a running run and queries).
    pub fn new(run: &str, options: &SessionOptions) -> Self {
        Self {
            run: run.to_owned(),
            options: SessionOptions {
                mode: Mode::Client,
                ..options.clone()
            },
            session: OnceLock::new(),
        }
    }

    fn session(&self) -> Result<&Session, String> {
        self.session
            .get_or_init(|| lida_transport::open(&self.options).map_err(|e| e.to_string()))
            .as_ref()
            .map_err(|e| format!("opening the session for the policy server: {e}"))
    }
}

impl PolicyServer for ZenohPolicyServer {
    fn ask(&self, fsm: &str, query: Vec<u8>, timeout: Duration) -> Result<Vec<u8>, String> {
        let key = policy_key(&self.run, fsm);
        let replies = self
            .session()?
            .get(&key)
            .payload(query)
            .consolidation(ConsolidationMode::None)
            // Zenoh's own timeout ends the query later than ours, so that a server that does
            // not answer is told apart (our timeout) from no server at all (no replier: zenoh
            // closes the query at once).
            .timeout(timeout + Duration::from_secs(1))
            .wait()
            .map_err(|e| format!("querying {key}: {e}"))?;
        let ms = timeout.as_millis();
        match replies.recv_timeout(timeout) {
            Ok(Some(reply)) => match reply.result() {
                Ok(sample) => Ok(sample.payload().to_bytes().into_owned()),
                Err(e) => Err(format!(
                    "the policy server at {key} replied an error: {}",
                    String::from_utf8_lossy(&e.payload().to_bytes())
                )),
            },
            Ok(None) => Err(format!(
                "no reply from the policy server at {key} within {ms} ms (timeout_ms)"
            )),
            Err(_) => Err(format!(
                "no policy server answers at {key} (it is not running, or has stopped)"
            )),
        }
    }
}

/// The policies an SMS node can build: the built-ins, with `remote` asking run `run`'s servers.
pub fn node_registry(run: &str, options: &SessionOptions) -> PolicyRegistry {
    let mut registry = PolicyRegistry::with_builtins();
    registry.connect_remote(Arc::new(ZenohPolicyServer::new(run, options)));
    registry
}

/// The policies a component of the registry's kind `kind` builds: those of a kind that
/// learns reach remote servers, the others never build one.
pub fn registry_for(
    kind: &lida_runtime::Kind,
    run: &str,
    options: &SessionOptions,
) -> PolicyRegistry {
    if kind.learns {
        node_registry(run, options)
    } else {
        PolicyRegistry::with_builtins()
    }
}

/// Subscribes to the live switch requests for the SMS `sms`; each decoded request goes to `tx`
/// (a garbage message is logged and dropped).
pub fn subscribe_switches(
    session: &Session,
    run: &str,
    sms: &str,
    tx: mpsc::Sender<SwitchRequest>,
) -> Result<zenoh::pubsub::Subscriber<()>, TransportError> {
    let key = keys::data(run, sms, SWITCH_PORT);
    let k = key.clone();
    session
        .declare_subscriber(&key)
        .callback(move |sample| {
            match lida_transport::decode::<SwitchRequest>(&k, &sample.payload().to_bytes()) {
                Ok(request) => {
                    let _ = tx.send(request);
                }
                Err(e) => tracing::error!("a learning-rate switch that is not one: {e}"),
            }
        })
        .wait()
        .map_err(|e| TransportError::declare("subscriber", &key, e))
}

/// The SMS node's side of live switches: the requests received, and where to report.
pub(crate) struct SwitchDesk {
    requests: mpsc::Receiver<SwitchRequest>,
    session: Session,
    applied_key: String,
    rejected_key: String,
    _subscriber: zenoh::pubsub::Subscriber<()>,
}

impl SwitchDesk {
    /// Listens for the switch requests of the SMS `sms` of run `run`.
    pub(crate) fn open(session: &Session, run: &str, sms: &str) -> Result<Self, TransportError> {
        let (tx, requests) = mpsc::channel();
        let subscriber = subscribe_switches(session, run, sms, tx)?;
        Ok(Self {
            requests,
            session: session.clone(),
            applied_key: keys::data(run, sms, APPLIED_PORT),
            rejected_key: keys::data(run, sms, REJECTED_PORT),
            _subscriber: subscriber,
        })
    }

    /// Before a cycle: hands the requests received so far to the SMS, reporting those it
    /// refuses.
    pub(crate) fn hand_over(&self, sms: &mut lida_sms::SensoryMotorSystem) {
        for request in self.requests.try_iter() {
            let id = request.request.clone();
            if let Err(e) = sms.request_switch(request.fsm.as_deref(), request.learning_rate, id) {
                let rejected = lida_sms::SwitchRejected {
                    request: request.request,
                    error: with_suggestion(&e),
                };
                tracing::warn!("learning-rate switch refused: {}", rejected.error);
                self.report(&self.rejected_key, &rejected);
            }
        }
    }

    /// After a cycle: reports the switches it applied, with their stamps.
    pub(crate) fn report_applied(&self, sms: &mut lida_sms::SensoryMotorSystem) {
        for applied in sms.take_applied_switches() {
            tracing::info!(
                "learning-rate policy `{}` in force from trial {} step {}",
                applied.learning_rate.policy,
                applied.trial,
                applied.step
            );
            self.report(&self.applied_key, &applied);
        }
    }

    fn report<T: serde::Serialize>(&self, key: &str, message: &T) {
        if let Err(e) = self
            .session
            .put(key, lida_transport::encode(message))
            .wait()
        {
            tracing::error!("publish on {key}: {e}");
        }
    }
}

/// A refused switch in words: for an unknown name (an FSM, a policy, a parameter), the closest
/// one ("did you mean") and the names there are.
pub(crate) fn with_suggestion(e: &lida_core::InvalidConfig) -> String {
    let mut text = e.to_string();
    if e.candidates.is_empty() {
        return text;
    }
    let candidates = e.candidates.iter().map(String::as_str);
    let closest = e.suggestion.clone().or_else(|| {
        let name = e.message.split('`').nth(1).unwrap_or_default();
        lida_config::did_you_mean(name, candidates.clone())
    });
    if let Some(closest) = closest {
        text += &format!("; did you mean `{closest}`?");
    }
    let names: Vec<&str> = candidates.collect();
    text += &format!(" (there are: {})", names.join(", "));
    text
}

#[cfg(test)]
mod tests {
    /// `lida policy set --fsm pushr` said only "unknown FSM".
    #[test]
    fn a_misspelt_fsm_gets_a_did_you_mean() {
        let e = lida_core::InvalidConfig::unknown("fsm", "FSM", "pushr", ["pusher", "avoider"]);
        assert_eq!(
            super::with_suggestion(&e),
            "fsm: unknown FSM `pushr`; did you mean `pusher`? (there are: pusher, avoider)"
        );
    }
}
