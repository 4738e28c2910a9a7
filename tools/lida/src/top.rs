//! `lida top --run-id R`: a live run's components, one row each, refreshed every second from
//! the samples they put on `lida/<run>/<component>/metrics`: cycles per second, processing
//! and input wait (p50, p99 over the last second), late and dropped inputs, queue depth, and
//! their process's CPU and resident memory. `--once` prints one table (every live component
//! reported, or `--wait` seconds passed) and exits; `--json` prints the rows as JSON.

use crate::topic::ConnectArgs;
use anyhow::{Result, anyhow, bail};
use clap::Args;
use lida_metrics::{ComponentSample, METRICS_PORT};
use lida_transport::keys;
use serde::Serialize;
use std::collections::{BTreeMap, BTreeSet};
use std::io::{IsTerminal, Write};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use zenoh::{Session, Wait};

/// Arguments of `lida top`.
#[derive(Args, Debug)]
pub struct TopArgs {
    /// The run to watch.
    #[arg(long)]
    run_id: String,
    /// Print one table and exit: once every live component has reported, or after --wait.
    #[arg(long)]
    once: bool,
    /// Print the rows as JSON (one array per refresh) instead of a table.
    #[arg(long)]
    json: bool,
    /// With --once: seconds to wait for every live component's first sample.
    #[arg(long, default_value_t = 10.0, value_parser = crate::launch::parse_seconds)]
    wait: f64,
    #[command(flatten)]
    connect: ConnectArgs,
}

/// One row of the table.
#[derive(Clone, Debug, PartialEq, Serialize)]
struct Row {
    component: String,
    cycles_total: u64,
    cycles_per_s: f64,
    processing_p50_s: Option<f64>,
    processing_p99_s: Option<f64>,
    wait_p50_s: Option<f64>,
    wait_p99_s: Option<f64>,
    late_total: u64,
    dropped_total: u64,
    queue_depth: u64,
    pid: u32,
    cpu_percent: Option<f64>,
    rss_bytes: Option<u64>,
}

impl Row {
    fn of(s: &ComponentSample) -> Self {
        Self {
            component: s.component.clone(),
            cycles_total: s.cycles_total,
            cycles_per_s: if s.window_s > 0.0 {
                s.cycles as f64 / s.window_s
            } else {
                0.0
            },
            processing_p50_s: s.processing.p50_s,
            processing_p99_s: s.processing.p99_s,
            wait_p50_s: s.wait.p50_s,
            wait_p99_s: s.wait.p99_s,
            late_total: s.late_total,
            dropped_total: s.dropped_total,
            queue_depth: s.queue_depth,
            pid: s.pid,
            cpu_percent: s.cpu_percent,
            rss_bytes: s.rss_bytes,
        }
    }
}

type Latest = Arc<Mutex<BTreeMap<String, ComponentSample>>>;

/// Runs `lida top`.
pub fn run(args: TopArgs) -> Result<()> {
    if !keys::valid_chunk(&args.run_id) {
        bail!(
            "run id `{}` must be non-empty, without / * $ ? # @ or spaces",
            args.run_id
        );
    }
    let session = args.connect.open()?;
    let latest: Latest = Arc::default();
    let into = latest.clone();
    let key = keys::data(&args.run_id, "*", METRICS_PORT);
    let _subscriber = session
        .declare_subscriber(&key)
        .callback(move |sample| {
            if let Ok(s) = serde_json::from_slice::<ComponentSample>(&sample.payload().to_bytes())
                && let Ok(mut latest) = into.lock()
            {
                latest.insert(s.component.clone(), s);
            }
        })
        .wait()
        .map_err(|e| anyhow!("subscribe to {key}: {e}"))?;
    if args.once {
        return once(&args, &session, &latest);
    }
    let terminal = std::io::stdout().is_terminal();
    loop {
        std::thread::sleep(Duration::from_secs(1));
        let rows = rows(&latest);
        let mut out = std::io::stdout().lock();
        if terminal && !args.json {
            write!(out, "\x1b[2J\x1b[H")?;
        }
        print(&mut out, &args, &rows)?;
        out.flush()?;
    }
}

/// `--once`: waits for a sample of every live component (or `--wait`), then prints them.
fn once(args: &TopArgs, session: &Session, latest: &Latest) -> Result<()> {
    let deadline = Instant::now() + Duration::from_secs_f64(args.wait);
    loop {
        let live = live_components(session, &args.run_id);
        let reported: BTreeSet<String> = latest
            .lock()
            .map_or_else(|_| BTreeSet::new(), |l| l.keys().cloned().collect());
        let complete = !reported.is_empty() && live.iter().all(|c| reported.contains(c));
        if complete || Instant::now() >= deadline {
            break;
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    let rows = rows(latest);
    if rows.is_empty() {
        bail!(
            "no metrics from run `{}` in {} s (is it running, and reachable at --connect? \
             launched with metrics off?)",
            args.run_id,
            args.wait
        );
    }
    print(&mut std::io::stdout().lock(), args, &rows)
}

/// The run's components with a liveliness token (not the launcher, recorders or viewers).
fn live_components(session: &Session, run: &str) -> BTreeSet<String> {
    let Ok(replies) = session
        .liveliness()
        .get(keys::alive_all(run))
        .timeout(Duration::from_secs(1))
        .wait()
    else {
        return BTreeSet::new();
    };
    let prefix = keys::alive(run, "");
    let others = [
        lida_node::launcher::LAUNCHER,
        lida_node::launcher::RECORDER,
        lida_node::launcher::VIEWER,
    ];
    let mut live = BTreeSet::new();
    while let Ok(reply) = replies.recv() {
        if let Ok(sample) = reply.result()
            && let Some(name) = sample.key_expr().as_str().strip_prefix(&prefix)
            && !others.iter().any(|o| name.starts_with(o))
        {
            live.insert(name.to_owned());
        }
    }
    live
}

fn rows(latest: &Latest) -> Vec<Row> {
    latest
        .lock()
        .map(|l| l.values().map(Row::of).collect())
        .unwrap_or_default()
}

fn print(out: &mut impl Write, args: &TopArgs, rows: &[Row]) -> Result<()> {
    if args.json {
        writeln!(out, "{}", serde_json::to_string(rows)?)?;
        return Ok(());
    }
    writeln!(
        out,
        "run {}  {:<18} {:>9} {:>9} {:>9} {:>9} {:>9} {:>6} {:>7} {:>5} {:>6} {:>8}",
        args.run_id,
        "component",
        "cycles/s",
        "proc p50",
        "proc p99",
        "wait p50",
        "wait p99",
        "late",
        "dropped",
        "queue",
        "CPU %",
        "RSS MiB"
    )?;
    let indent = " ".repeat(args.run_id.len() + 5);
    for r in rows {
        writeln!(
            out,
            "{indent}{:<18} {:>9.1} {:>9} {:>9} {:>9} {:>9} {:>6} {:>7} {:>5} {:>6} {:>8}",
            r.component,
            r.cycles_per_s,
            duration(r.processing_p50_s),
            duration(r.processing_p99_s),
            duration(r.wait_p50_s),
            duration(r.wait_p99_s),
            r.late_total,
            r.dropped_total,
            r.queue_depth,
            r.cpu_percent.map_or("-".into(), |c| format!("{c:.1}")),
            r.rss_bytes.map_or("-".into(), |b| format!(
                "{:.1}",
                b as f64 / (1024.0 * 1024.0)
            )),
        )?;
    }
    Ok(())
}

/// A duration for a person: µs below a millisecond, ms below a second, else s; `-`: none.
fn duration(seconds: Option<f64>) -> String {
    match seconds {
        None => "-".into(),
        Some(s) if s < 1e-3 => format!("{:.0}µs", s * 1e6),
        Some(s) if s < 1.0 => format!("{:.2}ms", s * 1e3),
        Some(s) => format!("{s:.2}s"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations_read_in_the_unit_that_fits() {
        assert_eq!(duration(None), "-");
        assert_eq!(duration(Some(42e-6)), "42µs");
        assert_eq!(duration(Some(1.5e-3)), "1.50ms");
        assert_eq!(duration(Some(2.0)), "2.00s");
    }
}
