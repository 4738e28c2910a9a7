//! The writer's side: a [`Meter`] per component instance, ticked once a cycle, over a
//! [`Tally`] shared with the [`Sampler`] that reads it once a second.

use crate::histogram::Histogram;
use crate::process::ProcessMeter;
use crate::sample::{ComponentSample, HistogramSample};
use lida_core::Stamp;
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, OnceLock};
use std::time::{Duration, Instant};

/// Everything one component measured since it started: cumulative.
#[derive(Clone, Debug, Default)]
pub struct Tally {
    /// Cycles processed.
    pub cycles: u64,
    /// Processing time per cycle.
    pub processing: Histogram,
    /// Time waiting for inputs per cycle: from the end of the previous cycle until this one
    /// could start (its last input in). Not observed for a component's first cycle.
    pub wait: Histogram,
    /// Inputs that came too late for their cycle (free-run: superseded before processed).
    pub late: u64,
    /// Inputs dropped (undecodable, another run's, out of step).
    pub dropped: u64,
    /// Output messages published.
    pub published: u64,
    /// Messages still queued at its inputs after the last cycle took its own.
    pub queue_depth: u64,
    /// The stamp of the last cycle.
    pub stamp: Option<Stamp>,
    ended: Option<Instant>,
}

/// What a cycle did besides taking time, given to [`Meter::end`].
#[derive(Clone, Copy, Debug)]
pub struct Cycle<'a> {
    /// The cycle.
    pub stamp: &'a Stamp,
    /// Messages it published.
    pub published: u64,
    /// Messages queued at its inputs once it took its own.
    pub queue_depth: u64,
    /// Late inputs since the start (cumulative: a node counts them already).
    pub late_total: u64,
    /// Dropped inputs since the start (cumulative).
    pub dropped_total: u64,
}

impl<'a> Cycle<'a> {
    /// A cycle of `stamp` that published `published` messages, with nothing queued, late or
    /// dropped (the in-process executor's).
    pub fn of(stamp: &'a Stamp, published: usize) -> Self {
        Self {
            stamp,
            published: published as u64,
            queue_depth: 0,
            late_total: 0,
            dropped_total: 0,
        }
    }
}

/// One component instance's meter: cheap to tick (a clock read at each end and an uncontended
/// lock), a no-op when metrics are off.
#[derive(Clone, Debug, Default)]
pub struct Meter {
    tally: Option<Arc<Mutex<Tally>>>,
}

impl Meter {
    /// A meter that measures nothing.
    pub fn off() -> Self {
        Self { tally: None }
    }

    /// Whether it measures.
    pub fn is_on(&self) -> bool {
        self.tally.is_some()
    }

    /// A cycle starts now (its inputs are in): `None` when off.
    pub fn start(&self) -> Option<Instant> {
        self.tally.as_ref().map(|_| Instant::now())
    }

    /// The cycle that [`Meter::start`] began ended now.
    pub fn end(&self, started: Option<Instant>, cycle: Cycle<'_>) {
        let (Some(tally), Some(started)) = (&self.tally, started) else {
            return;
        };
        let now = Instant::now();
        let Ok(mut t) = tally.lock() else { return };
        t.cycles += 1;
        t.processing.observe((now - started).as_secs_f64());
        if let Some(ended) = t.ended {
            t.wait
                .observe(started.saturating_duration_since(ended).as_secs_f64());
        }
        t.ended = Some(now);
        t.published += cycle.published;
        t.queue_depth = cycle.queue_depth;
        t.late = cycle.late_total;
        t.dropped = cycle.dropped_total;
        if t.stamp.as_ref() != Some(cycle.stamp) {
            t.stamp = Some(cycle.stamp.clone());
        }
    }

    /// Its tally now.
    pub fn tally(&self) -> Option<Tally> {
        self.tally.as_ref()?.lock().ok().map(|t| t.clone())
    }
}

/// The meters of a process, by (run, component).
#[derive(Debug)]
pub struct Registry {
    enabled: AtomicBool,
    meters: Mutex<Vec<(String, String, Meter)>>,
    /// Runs whose samples are asked for now ([`Registry::flush`]).
    flushes: Mutex<Vec<String>>,
    flushed: Condvar,
}

impl Default for Registry {
    fn default() -> Self {
        Self {
            enabled: AtomicBool::new(true),
            meters: Mutex::new(Vec::new()),
            flushes: Mutex::new(Vec::new()),
            flushed: Condvar::new(),
        }
    }
}

/// The process's registry (metrics are on unless [`Registry::set_enabled`] turns them off).
pub fn global() -> &'static Registry {
    static GLOBAL: OnceLock<Registry> = OnceLock::new();
    GLOBAL.get_or_init(Registry::default)
}

impl Registry {
    /// Turns metering on or off for meters handed out from now on.
    pub fn set_enabled(&self, enabled: bool) {
        self.enabled.store(enabled, Ordering::Relaxed);
    }

    /// Whether meters handed out now measure.
    pub fn enabled(&self) -> bool {
        self.enabled.load(Ordering::Relaxed)
    }

    /// The meter of `component` in run `run`: a fresh one (replacing an earlier one of that
    /// name: a restarted component counts again), or [`Meter::off`] when metrics are off.
    pub fn meter(&self, run: &str, component: &str) -> Meter {
        if !self.enabled() {
            return Meter::off();
        }
        let meter = Meter {
            tally: Some(Arc::new(Mutex::new(Tally::default()))),
        };
        if let Ok(mut meters) = self.meters.lock() {
            meters.retain(|(r, c, _)| !(r == run && c == component));
            meters.push((run.to_owned(), component.to_owned(), meter.clone()));
        }
        meter
    }

    /// The tallies of run `run`'s components, in the order they were metered.
    pub fn tallies(&self, run: &str) -> Vec<(String, Tally)> {
        let Ok(meters) = self.meters.lock() else {
            return Vec::new();
        };
        meters
            .iter()
            .filter(|(r, ..)| r == run)
            .filter_map(|(_, c, m)| Some((c.clone(), m.tally()?)))
            .collect()
    }

    /// Asks run `run`'s publisher for its samples now, not at the next second: a component
    /// that ran its last cycle says so while the run's recorder still listens.
    pub fn flush(&self, run: &str) {
        if let Ok(mut flushes) = self.flushes.lock() {
            flushes.push(run.to_owned());
            self.flushed.notify_all();
        }
    }

    /// Waits up to `timeout` for a [`Registry::flush`] of `run`: `true` if one came.
    pub fn wait_for_flush(&self, run: &str, timeout: Duration) -> bool {
        let Ok(flushes) = self.flushes.lock() else {
            return false;
        };
        let Ok((mut flushes, _)) = self
            .flushed
            .wait_timeout_while(flushes, timeout, |f| !f.iter().any(|r| r == run))
        else {
            return false;
        };
        let asked = flushes.iter().any(|r| r == run);
        flushes.retain(|r| r != run);
        asked
    }

    /// Forgets run `run`'s meters.
    pub fn forget(&self, run: &str) {
        if let Ok(mut meters) = self.meters.lock() {
            meters.retain(|(r, ..)| r != run);
        }
    }
}

/// Turns tallies into samples: each one's window since the previous sample of the same
/// component, and the process's CPU and RSS.
#[derive(Debug)]
pub struct Sampler {
    previous: HashMap<String, (Tally, Instant, u64)>,
    process: ProcessMeter,
    started: Instant,
}

impl Default for Sampler {
    fn default() -> Self {
        Self::new()
    }
}

impl Sampler {
    /// A sampler whose first window starts now.
    pub fn new() -> Self {
        Self {
            previous: HashMap::new(),
            process: ProcessMeter::new(),
            started: Instant::now(),
        }
    }

    /// A sample of every tally of `run` in `registry`; `last` marks the final ones.
    pub fn sample(&mut self, registry: &Registry, run: &str, last: bool) -> Vec<ComponentSample> {
        let process = self.process.read();
        let now = Instant::now();
        registry
            .tallies(run)
            .into_iter()
            .map(|(component, tally)| {
                let (before, since, seq) = match self.previous.get(&component) {
                    Some((t, at, seq)) => (t.clone(), *at, seq + 1),
                    None => (Tally::default(), self.started, 0),
                };
                let sample = ComponentSample {
                    component: component.clone(),
                    stamp: tally.stamp.clone(),
                    seq,
                    last,
                    window_s: (now - since).as_secs_f64(),
                    cycles: tally.cycles - before.cycles.min(tally.cycles),
                    cycles_total: tally.cycles,
                    processing: HistogramSample::of(&tally.processing, &before.processing),
                    wait: HistogramSample::of(&tally.wait, &before.wait),
                    late_total: tally.late,
                    dropped_total: tally.dropped,
                    published_total: tally.published,
                    queue_depth: tally.queue_depth,
                    pid: std::process::id(),
                    cpu_percent: process.cpu_percent,
                    cpu_seconds_total: process.cpu_seconds,
                    rss_bytes: process.rss_bytes,
                };
                self.previous.insert(component, (tally, now, seq));
                sample
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lida_core::RunId;

    fn stamp(step: u32) -> Stamp {
        Stamp {
            run_id: RunId::new("r"),
            trial: 0,
            step,
            virtual_ns: u64::from(step) * 100,
            closing: false,
        }
    }

    #[test]
    fn a_meter_counts_cycles_and_the_sampler_windows_them() {
        let registry = Registry::default();
        let meter = registry.meter("r", "pam");
        for step in 0..3 {
            let started = meter.start();
            meter.end(
                started,
                Cycle {
                    stamp: &stamp(step),
                    published: 2,
                    queue_depth: 1,
                    late_total: 0,
                    dropped_total: u64::from(step),
                },
            );
        }
        let mut sampler = Sampler::new();
        let first = sampler.sample(&registry, "r", false);
        assert_eq!(first.len(), 1);
        let s = &first[0];
        assert_eq!((s.component.as_str(), s.seq, s.cycles), ("pam", 0, 3));
        assert_eq!(
            (s.published_total, s.dropped_total, s.queue_depth),
            (6, 2, 1)
        );
        assert_eq!(s.processing.count(), 3);
        assert_eq!(s.wait.count(), 2, "no wait before the first cycle");
        assert_eq!(s.stamp.as_ref().map(|t| t.step), Some(2));
        let second = sampler.sample(&registry, "r", true);
        assert_eq!(
            (second[0].seq, second[0].cycles, second[0].cycles_total),
            (1, 0, 3)
        );
        assert!(second[0].last);
        assert_eq!(second[0].processing.p50_s, None, "nothing in the window");
        assert!(sampler.sample(&registry, "other", false).is_empty());
    }

    #[test]
    fn a_flush_wakes_the_run_it_names_only() {
        let registry = Arc::new(Registry::default());
        assert!(!registry.wait_for_flush("r", Duration::from_millis(1)));
        let asker = registry.clone();
        let thread = std::thread::spawn(move || asker.flush("r"));
        assert!(registry.wait_for_flush("r", Duration::from_secs(60)));
        thread.join().unwrap();
        registry.flush("other");
        assert!(!registry.wait_for_flush("r", Duration::from_millis(1)));
    }

    #[test]
    fn a_disabled_registry_hands_out_meters_that_do_nothing() {
        let registry = Registry::default();
        registry.set_enabled(false);
        let meter = registry.meter("r", "sms");
        assert!(!meter.is_on());
        assert_eq!(meter.start(), None);
        assert!(registry.tallies("r").is_empty());
    }
}
