//! `lida launch --metrics ADDR`: the Prometheus page of every component of the run, from the
//! newest sample each one put on `lida/<run>/<component>/metrics` (so a node on another host
//! shows as well as a local one; the page is at most a sample, one second, behind).

use super::LaunchError;
use lida_metrics::http::MetricsServer;
use lida_metrics::{ComponentSample, METRICS_PORT};
use lida_transport::{TransportError, keys};
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};
use zenoh::{Session, Wait};

/// Whether the run's components measure themselves, and where the launcher serves them.
#[derive(Clone, Debug)]
pub struct MetricsOptions {
    /// The nodes meter their cycles and put samples on the bus (`false`: `lida node
    /// --no-metrics`, for the bench's run without them).
    pub on: bool,
    /// Serve the Prometheus text format at `http://ADDR/metrics` (`HOST:PORT`).
    pub serve: Option<String>,
}

impl Default for MetricsOptions {
    fn default() -> Self {
        Self {
            on: true,
            serve: None,
        }
    }
}

/// The launcher's metrics page, up while it is held.
pub(super) struct Served {
    _subscriber: zenoh::pubsub::Subscriber<()>,
    _server: MetricsServer,
}

/// Serves the run's metrics if `options` asks for it; says where on standard error.
pub(super) fn serve(
    options: &MetricsOptions,
    session: &Session,
    run: &str,
) -> Result<Option<Served>, LaunchError> {
    let Some(addr) = &options.serve else {
        return Ok(None);
    };
    let latest: Arc<Mutex<BTreeMap<String, ComponentSample>>> = Arc::default();
    let key = keys::data(run, "*", METRICS_PORT);
    let into = latest.clone();
    let subscriber = session
        .declare_subscriber(&key)
        .callback(move |sample| {
            let bytes = sample.payload().to_bytes();
            match serde_json::from_slice::<ComponentSample>(&bytes) {
                Ok(s) => {
                    if let Ok(mut latest) = into.lock() {
                        latest.insert(s.component.clone(), s);
                    }
                }
                Err(e) => tracing::debug!("{}: not a metrics sample: {e}", sample.key_expr()),
            }
        })
        .wait()
        .map_err(|e| TransportError::declare("subscriber", &key, e))?;
    let page = Arc::new(move || {
        let samples: Vec<ComponentSample> = latest
            .lock()
            .map(|l| l.values().cloned().collect())
            .unwrap_or_default();
        lida_metrics::prometheus::render(&samples)
    });
    let server = MetricsServer::start(addr, page)?;
    eprintln!("metrics: http://{}/metrics", server.addr());
    Ok(Some(Served {
        _subscriber: subscriber,
        _server: server,
    }))
}
