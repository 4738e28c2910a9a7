//! A node process's metrics on the bus: once a second a [`ComponentSample`] of each of its
//! components on `lida/<run>/<component>/metrics` (`lida top`, recorders and the launcher's
//! `--metrics` page read them), at once when a component asks (its last cycle:
//! [`lida_metrics::Registry::flush`]), and a last one when the process stops. Samples go out
//! on a thread of their own (blocking like every put, so a recorder loses none): metrics never
//! hold up a run's cycles.
//!
//! [`ComponentSample`]: lida_metrics::ComponentSample

use lida_metrics::{METRICS_PORT, Sampler, global};
use lida_transport::keys;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;
use zenoh::{Session, Wait};

/// How often samples go out.
pub const SAMPLE_EVERY: Duration = Duration::from_secs(1);

/// The thread that publishes a process's samples; dropping it publishes the last ones.
#[derive(Debug)]
pub struct Publishing {
    run: String,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Publishing {
    /// Publishes the samples of run `run`'s components metered in this process (none when
    /// metrics are off).
    pub fn start(session: &Session, run: &str) -> Option<Self> {
        if !global().enabled() {
            return None;
        }
        let stop = Arc::new(AtomicBool::new(false));
        let (session, name, stopped) = (session.clone(), run.to_owned(), stop.clone());
        let thread = std::thread::Builder::new()
            .name("metrics".into())
            .spawn(move || {
                let (run, mut sampler) = (name, Sampler::new());
                loop {
                    global().wait_for_flush(&run, SAMPLE_EVERY);
                    let last = stopped.load(Ordering::Relaxed);
                    put_samples(&session, &run, &mut sampler, last);
                    if last {
                        global().forget(&run);
                        return;
                    }
                }
            })
            .ok()?;
        Some(Self {
            run: run.to_owned(),
            stop,
            thread: Some(thread),
        })
    }
}

impl Drop for Publishing {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        global().flush(&self.run);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

fn put_samples(session: &Session, run: &str, sampler: &mut Sampler, last: bool) {
    for sample in sampler.sample(global(), run, last) {
        let key = keys::data(run, &sample.component, METRICS_PORT);
        if let Err(e) = session
            .put(&key, sample.to_json())
            .congestion_control(zenoh::qos::CongestionControl::Block)
            .wait()
        {
            tracing::debug!("metrics: cannot put on `{key}`: {e}");
        }
    }
}
