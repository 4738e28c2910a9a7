//! A node's live parameters on the bus (`lida param get|set`): requests come on
//! `lida/<run>/<instance>/param` ([`ParamRequest`]); each is checked as at load and made at the
//! cycle the instance's kind allows (`lida_runtime::params`), then said on
//! `.../param/applied` with that cycle's stamp ([`ParamChange`]) or on `.../param/rejected`
//! with the error naming the field. `lida/<run>/<instance>/@params` answers the parameters in
//! force now, as JSON.

use lida_core::Stamp;
use lida_core::config::{AgentConfig, WorldConfig};
use lida_graph::ports::{PARAM_APPLIED_PORT, PARAM_PORT, PARAM_QUERY, PARAM_REJECTED_PORT};
use lida_runtime::{BuildContext, Module, ParamChange, ParamRejected, ParamRequest, Retuner};
use lida_sms::PolicyRegistry;
use lida_transport::{TransportError, keys};
use std::sync::{Arc, Mutex, mpsc};
use zenoh::{Session, Wait};

/// What a rebuilt module is built from: the run's configs and seed, known at its start.
struct Configs {
    agent: AgentConfig,
    world: WorldConfig,
    seed: u64,
    policies: PolicyRegistry,
}

/// One instance's side of live parameters.
pub(crate) struct ParamDesk {
    instance: String,
    requests: mpsc::Receiver<ParamRequest>,
    retuner: Arc<Mutex<Retuner>>,
    configs: Arc<Mutex<Option<Configs>>>,
    session: Session,
    applied_key: String,
    rejected_key: String,
    _subscriber: zenoh::pubsub::Subscriber<()>,
    _queryable: zenoh::query::Queryable<()>,
}

impl ParamDesk {
    /// Listens for the parameter requests of instance `instance` of `graph`, run `run`, and
    /// answers what its parameters are.
    pub(crate) fn open(
        session: &Session,
        run: &str,
        instance: &str,
        graph: &lida_graph::Graph,
    ) -> Result<Self, TransportError> {
        let (tx, requests) = mpsc::channel();
        let key = keys::data(run, instance, PARAM_PORT);
        let k = key.clone();
        let subscriber = session
            .declare_subscriber(&key)
            .callback(move |sample| {
                match lida_transport::decode::<ParamRequest>(&k, &sample.payload().to_bytes()) {
                    Ok(request) => {
                        let _ = tx.send(request);
                    }
                    Err(e) => tracing::error!("a parameter request that is not one: {e}"),
                }
            })
            .wait()
            .map_err(|e| TransportError::declare("subscriber", &key, e))?;
        let retuner = Arc::new(Mutex::new(Retuner::new(graph)));
        let configs = Arc::new(Mutex::new(None::<Configs>));
        let queryable = serve_params(session, run, instance, &retuner, &configs)?;
        Ok(Self {
            instance: instance.to_owned(),
            requests,
            retuner,
            configs,
            session: session.clone(),
            applied_key: keys::data(run, instance, PARAM_APPLIED_PORT),
            rejected_key: keys::data(run, instance, PARAM_REJECTED_PORT),
            _subscriber: subscriber,
            _queryable: queryable,
        })
    }

    /// The run started with these configs: requests can be checked from now on.
    pub(crate) fn start(
        &self,
        agent: &AgentConfig,
        world: &WorldConfig,
        seed: u64,
        policies: PolicyRegistry,
    ) {
        if let Ok(mut configs) = self.configs.lock() {
            *configs = Some(Configs {
                agent: agent.clone(),
                world: world.clone(),
                seed,
                policies,
            });
        }
    }

    /// Before the cycle `stamp`: checks the requests received so far (reporting those refused)
    /// and puts the changes due in place of `module`, reporting each with its stamp.
    pub(crate) fn before_cycle(&self, stamp: &Stamp, module: &mut Box<dyn Module>) {
        let (Ok(configs), Ok(mut retuner)) = (self.configs.lock(), self.retuner.lock()) else {
            return;
        };
        let Some(c) = configs.as_ref() else {
            return;
        };
        let pending: Vec<ParamRequest> = self.requests.try_iter().collect();
        if !pending.is_empty() {
            match BuildContext::new(&c.agent, &c.world, c.seed, &c.policies) {
                Ok(ctx) => {
                    for request in pending {
                        let id = request.request.clone();
                        if let Err(e) = retuner.ask(request, &ctx, None) {
                            self.refuse(id, crate::policy::with_suggestion(&e));
                        }
                    }
                }
                Err(e) => tracing::error!("live parameters: the run's configs: {e}"),
            }
        }
        if retuner.is_idle() {
            return;
        }
        for ready in retuner.due(stamp) {
            match ready.install(module) {
                Ok(change) => self.applied(&change),
                Err(e) => tracing::error!("live parameters of {}: {e}", self.instance),
            }
        }
    }

    fn refuse(&self, request: Option<String>, error: String) {
        tracing::warn!("parameter change refused: {error}");
        self.report(&self.rejected_key, &ParamRejected { request, error });
    }

    fn applied(&self, change: &ParamChange) {
        tracing::info!(
            "{} from trial {} step {}",
            change.describe(),
            change.trial,
            change.step
        );
        self.report(&self.applied_key, change);
    }

    fn report<T: serde::Serialize>(&self, key: &str, message: &T) {
        if let Err(e) = self
            .session
            .put(key, lida_transport::encode(message))
            .congestion_control(zenoh::qos::CongestionControl::Block)
            .wait()
        {
            tracing::error!("publish on {key}: {e}");
        }
    }
}

/// `lida/<run>/<instance>/@params`: the instance's parameters with the changes asked for so
/// far, as a JSON object (an error text before the run has started).
fn serve_params(
    session: &Session,
    run: &str,
    instance: &str,
    retuner: &Arc<Mutex<Retuner>>,
    configs: &Arc<Mutex<Option<Configs>>>,
) -> Result<zenoh::query::Queryable<()>, TransportError> {
    let key = keys::data(run, instance, PARAM_QUERY);
    let (reply_key, name) = (key.clone(), instance.to_owned());
    let (retuner, configs) = (retuner.clone(), configs.clone());
    session
        .declare_queryable(&key)
        .callback(move |query| {
            let answer = match (configs.lock(), retuner.lock()) {
                (Ok(c), Ok(r)) => match c.as_ref() {
                    Some(c) => r.params(&name, &c.agent).map_err(|e| e.to_string()),
                    None => Err(format!("{name}: the run has not started yet")),
                },
                _ => Err(format!("{name}: a panic poisoned its parameters")),
            };
            let replied = match answer {
                Ok(params) => query
                    .reply(&reply_key, lida_transport::encode(&params))
                    .wait(),
                Err(e) => query.reply_err(e.into_bytes()).wait(),
            };
            if let Err(e) = replied {
                tracing::debug!("@params reply failed: {e}");
            }
        })
        .wait()
        .map_err(|e| TransportError::declare("queryable", &key, e))
}
