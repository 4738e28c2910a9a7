//! Per-component metrics of a run, live and recorded.
//!
//! Each component measures every cycle ([`Meter::start`], [`Meter::end`]): its processing
//! time, the time it waited for its inputs (since its previous cycle ended), its late and
//! dropped inputs, the outputs it published and the messages still queued at its inputs.
//! Durations go into fixed-bucket [`Histogram`]s in seconds. Once a second a [`Sampler`] turns
//! each component's [`Tally`] into a [`ComponentSample`] (window quantiles and cumulative
//! totals, with its process's CPU and RSS from `/proc`): what a node publishes on
//! `lida/<run>/<component>/metrics`, what `lida top` shows, what recordings keep on
//! `/lida/metrics`. [`prometheus::render`] writes samples in the Prometheus text format and
//! [`http::MetricsServer`] serves it at `http://ADDR/metrics`.
//!
//! Wall time here is for metrics only: nothing in a run decides on it (the environment owns
//! time). A disabled registry ([`Registry::set_enabled`]) hands out meters that do nothing and
//! read no clock.

pub mod histogram;
pub mod http;
mod meter;
pub mod process;
pub mod prometheus;
mod sample;

pub use histogram::Histogram;
pub use meter::{Cycle, Meter, Registry, Sampler, Tally, global};
pub use sample::{ComponentSample, HistogramSample, METRICS_PORT, METRICS_TOPIC};

/// Why metrics could not be served.
#[derive(Debug, thiserror::Error)]
pub enum MetricsError {
    /// The metrics address is not `HOST:PORT`.
    #[error("--metrics `{addr}`: not an address HOST:PORT ({reason})")]
    BadAddress {
        /// What was given.
        addr: String,
        /// Why it is not one.
        reason: String,
    },
    /// The address could not be bound.
    #[error("--metrics `{addr}`: cannot listen there: {source}")]
    Bind {
        /// The address.
        addr: String,
        /// The system's words.
        #[source]
        source: std::io::Error,
    },
}
