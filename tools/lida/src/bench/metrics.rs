//! `lida bench --metrics`: what per-component metrics cost the launched lockstep cycle. Runs
//! with them (every node meters its cycles and puts a sample a second; the launcher serves
//! `--metrics` and this bench scrapes it once a second, as Prometheus would) against runs with
//! them off (`lida node --no-metrics`), alternating within each round so that drifts of the
//! machine fall on both alike; medians compared.

use super::{launched_cycle, list_us, median};
use anyhow::Result;
use lida_core::RunId;
use lida_node::launcher::{LaunchOptions, MetricsOptions};
use lida_runtime::Protocol;
use lida_transport::session::free_loopback_endpoint;
use std::io::{Read, Write};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// Runs `rounds` rounds of (without, with) metrics of `options` and prints the rows.
pub(super) fn run(options: &LaunchOptions, rounds: usize) -> Result<()> {
    let (mut off, mut on) = (Vec::new(), Vec::new());
    for round in 0..rounds.max(1) {
        let order = if round % 2 == 0 {
            [false, true]
        } else {
            [true, false]
        };
        for metered in order {
            let addr = metered.then(free_address).transpose()?;
            let fresh = LaunchOptions {
                protocol: Protocol {
                    run_id: RunId::new(crate::launch::fresh_run_id()),
                    ..options.protocol.clone()
                },
                listen: Some(free_loopback_endpoint()?),
                metrics: MetricsOptions {
                    on: metered,
                    serve: addr.clone(),
                },
                ..options.clone()
            };
            let scraper = addr.map(Scraper::start);
            let cycle = launched_cycle(&fresh)?.0;
            let scrapes = scraper.map_or(0, Scraper::stop);
            if metered {
                println!(
                    "  round {round}: with metrics {:.1} µs, {scrapes} scrapes",
                    cycle * 1e6
                );
                on.push(cycle);
            } else {
                println!("  round {round}: without     {:.1} µs", cycle * 1e6);
                off.push(cycle);
            }
        }
    }
    let (plain, metered) = (median(off.clone()), median(on.clone()));
    println!(
        "lockstep cycle, 9 processes, metrics off:        {:>8.1} µs  (runs: {})",
        plain * 1e6,
        list_us(&off)
    );
    println!(
        "lockstep cycle, 9 processes, metrics on, scraped: {:>8.1} µs  (runs: {})",
        metered * 1e6,
        list_us(&on)
    );
    println!(
        "metrics cost: {:+.1}% of the cycle (median against median)",
        (metered / plain - 1.0) * 100.0
    );
    Ok(())
}

/// A loopback address whose port was free a moment ago.
fn free_address() -> Result<String> {
    let listener = std::net::TcpListener::bind("127.0.0.1:0")?;
    Ok(listener.local_addr()?.to_string())
}

/// GETs `/metrics` once a second, as a Prometheus scrape would.
struct Scraper {
    stop: Arc<AtomicBool>,
    thread: std::thread::JoinHandle<u64>,
}

impl Scraper {
    fn start(addr: String) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let stopped = stop.clone();
        let thread = std::thread::spawn(move || {
            let mut scrapes = 0;
            while !stopped.load(Ordering::Relaxed) {
                if let Ok(mut s) = std::net::TcpStream::connect(&addr) {
                    let mut page = Vec::new();
                    if write!(s, "GET /metrics HTTP/1.0\r\n\r\n").is_ok()
                        && s.read_to_end(&mut page).is_ok()
                    {
                        scrapes += 1;
                    }
                }
                std::thread::sleep(Duration::from_secs(1));
            }
            scrapes
        });
        Self { stop, thread }
    }

    fn stop(self) -> u64 {
        self.stop.store(true, Ordering::Relaxed);
        self.thread.join().unwrap_or(0)
    }
}
