//! Per-component metrics of launched runs, through the parts a user has: a real Prometheus
//! (Debian's `prometheus`) scraping `lida launch --metrics`, read back over its HTTP API;
//! `lida top --once`; and a recording's `/lida/metrics` channel read by the Python `mcap`
//! reader, with `lida inspect`'s summary of it.

mod common;

use common::{free_endpoint, lida, ok, root, run_id};
use serde_json::Value;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// The instances of the paper's graph, each a metered component.
const COMPONENTS: [&str; 9] = [
    "environment",
    "sensory_memory",
    "pam",
    "csm",
    "attention",
    "global_workspace",
    "procedural_memory",
    "action_selection",
    "sms",
];

/// A child killed (SIGINT first: the launcher stops its nodes) and reaped on drop.
struct Stopped(Child);

impl Drop for Stopped {
    fn drop(&mut self) {
        let _ = Command::new("kill")
            .args(["-INT", &self.0.id().to_string()])
            .status();
        let deadline = Instant::now() + Duration::from_secs(20);
        while self.0.try_wait().ok().flatten().is_none() && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// A long launched run serving its metrics on a free port: (the launcher, run id, Zenoh
/// endpoint, metrics address as the launcher printed it).
fn launch_with_metrics(tag: &str) -> (Stopped, String, String, String) {
    let (run, endpoint) = (run_id(tag), free_endpoint());
    let mut child = lida()
        .args([
            "launch", "--trials", "1000", "--steps", "500", "--run-id", &run,
        ])
        .args(["--listen", &endpoint, "--metrics", "127.0.0.1:0"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = child.stderr.take().unwrap();
    let child = Stopped(child);
    let (tx, rx) = mpsc::channel();
    // Reads the launcher's standard error to its end, so that it never blocks on it.
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if let Some(addr) = line
                .strip_prefix("metrics: http://")
                .and_then(|rest| rest.strip_suffix("/metrics"))
            {
                let _ = tx.send(addr.to_owned());
            }
        }
    });
    let addr = rx
        .recv_timeout(Duration::from_secs(60))
        .expect("the launcher never said where its metrics are");
    (child, run, endpoint, addr)
}

/// `GET path` over HTTP/1.0 (no chunked replies): (status line, body).
fn http_get(addr: &str, path: &str) -> std::io::Result<(String, String)> {
    let mut stream = TcpStream::connect(addr)?;
    stream.set_read_timeout(Some(Duration::from_secs(10)))?;
    write!(stream, "GET {path} HTTP/1.0\r\nHost: {addr}\r\n\r\n")?;
    let mut reply = String::new();
    stream.read_to_string(&mut reply)?;
    let (head, body) = reply.split_once("\r\n\r\n").unwrap_or((&reply, ""));
    Ok((
        head.lines().next().unwrap_or("").to_owned(),
        body.to_owned(),
    ))
}

/// A real Prometheus scraping `target` every second, from a config of its own, on a free
/// port: (the server, its address, its folder).
fn prometheus(target: &str) -> (Stopped, String, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("prometheus.yml");
    std::fs::write(
        &config,
        format!(
            "global: {{ scrape_interval: 1s, evaluation_interval: 1s }}\n\
             scrape_configs:\n  - job_name: lida\n    static_configs:\n      - targets: ['{target}']\n"
        ),
    )
    .unwrap();
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let addr = format!("127.0.0.1:{port}");
    let child = Command::new("prometheus")
        .arg(format!("--config.file={}", config.display()))
        .arg(format!(
            "--storage.tsdb.path={}",
            dir.path().join("data").display()
        ))
        .arg(format!("--web.listen-address={addr}"))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("Debian's `prometheus` (apt-get install -y prometheus)");
    (Stopped(child), addr, dir)
}

/// Prometheus's answer to `query`: its result vector (empty while nothing is scraped yet).
fn query(prometheus: &str, query: &str) -> Vec<Value> {
    let encoded: String = query
        .bytes()
        .map(|b| match b {
            b'a'..=b'z' | b'A'..=b'Z' | b'0'..=b'9' | b'_' => (b as char).to_string(),
            _ => format!("%{b:02X}"),
        })
        .collect();
    let Ok((status, body)) = http_get(prometheus, &format!("/api/v1/query?query={encoded}")) else {
        return Vec::new();
    };
    if !status.contains("200") {
        return Vec::new();
    }
    let v: Value = serde_json::from_str(&body).unwrap_or_default();
    v["data"]["result"].as_array().cloned().unwrap_or_default()
}

/// The components of `series` (Prometheus results) whose value is above 0.
fn positive_components(series: &[Value]) -> Vec<String> {
    let mut names: Vec<String> = series
        .iter()
        .filter(|s| {
            s["value"][1]
                .as_str()
                .and_then(|v| v.parse::<f64>().ok())
                .is_some_and(|v| v > 0.0)
        })
        .filter_map(|s| s["metric"]["component"].as_str().map(str::to_owned))
        .collect();
    names.sort();
    names
}

fn sorted(names: &[&str]) -> Vec<String> {
    let mut v: Vec<String> = names.iter().map(|s| (*s).to_owned()).collect();
    v.sort();
    v
}

#[test]
fn prometheus_scrapes_a_launched_run_and_top_shows_every_component() {
    let (_launch, run, endpoint, addr) = launch_with_metrics("prom");
    let (status, page) = http_get(&addr, "/metrics").unwrap();
    assert!(status.contains("200"), "{status}");
    assert!(
        page.contains("# TYPE lida_processing_seconds histogram"),
        "{page}"
    );
    let (_server, server, _dir) = prometheus(&addr);
    // Poll: the first scrape can take longer than an interval after start-up.
    let deadline = Instant::now() + Duration::from_secs(120);
    let all = sorted(&COMPONENTS);
    let (mut cycles, mut processed) = (Vec::new(), Vec::new());
    while Instant::now() < deadline {
        cycles = positive_components(&query(&server, "lida_cycles_total"));
        processed = positive_components(&query(
            &server,
            "sum by (component) (lida_processing_seconds_bucket{le=\"+Inf\"})",
        ));
        if cycles == all && processed == all {
            break;
        }
        std::thread::sleep(Duration::from_millis(250));
    }
    assert_eq!(cycles, all, "lida_cycles_total in Prometheus");
    assert_eq!(
        processed, all,
        "lida_processing_seconds_bucket in Prometheus"
    );
    let job = query(&server, "lida_outputs_published_total{component=\"pam\"}");
    assert_eq!(job.len(), 1, "{job:?}");
    assert_eq!(job[0]["metric"]["job"], "lida", "{job:?}");
    let p99 = query(
        &server,
        "histogram_quantile(0.99, lida_processing_seconds_bucket{component=\"sms\"})",
    );
    let p99: f64 = p99[0]["value"][1].as_str().unwrap().parse().unwrap();
    assert!(p99 > 0.0 && p99 <= 10.0, "sms processing p99 {p99} s");

    // `lida top`: one row per component, from the same run.
    let top = |json: bool| {
        let mut c = lida();
        c.args(["top", "--run-id", &run, "--connect", &endpoint, "--once"]);
        if json {
            c.arg("--json");
        }
        ok(c.output().unwrap(), "lida top --once")
    };
    let rows: Vec<Value> = serde_json::from_str(top(true).trim()).unwrap();
    let mut names: Vec<&str> = rows
        .iter()
        .map(|r| r["component"].as_str().unwrap())
        .collect();
    names.sort();
    assert_eq!(names, {
        let mut n = COMPONENTS.to_vec();
        n.sort();
        n
    });
    for row in &rows {
        assert!(row["cycles_total"].as_u64().unwrap() > 0, "{row}");
        assert!(row["rss_bytes"].as_u64().unwrap() > 0, "{row}");
        assert!(row["pid"].as_u64().unwrap() > 0, "{row}");
    }
    let table = top(false);
    for name in COMPONENTS {
        assert!(
            table.lines().any(|l| l.contains(name)),
            "{name} in\n{table}"
        );
    }
    assert!(
        table.contains("proc p99") && table.contains("RSS MiB"),
        "{table}"
    );
}

#[test]
fn a_launched_recording_has_every_components_samples_and_inspect_sums_them() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("run.mcap");
    let (trials, steps) = (2u64, 150u64);
    ok(
        lida()
            .args(["launch", "--trials", "2", "--steps", "150", "--seed", "3"])
            .args(["--run-id", &run_id("rec"), "--listen", &free_endpoint()])
            .arg("--record")
            .arg(&file)
            .output()
            .unwrap(),
        "lida launch --record",
    );
    let out = Command::new("python3")
        .arg(root().join("tests/python/read_metrics.py"))
        .arg(&file)
        .output()
        .unwrap();
    let read: Value = serde_json::from_str(&ok(out, "read_metrics.py")).unwrap();
    assert_eq!(read["schema"], "lida.ComponentSample");
    assert_eq!(read["schema_encoding"], "jsonschema");
    assert_eq!(read["encoding"], "json");
    let samples = read["samples"].as_array().unwrap();
    for name in COMPONENTS {
        let mine: Vec<&Value> = samples.iter().filter(|s| s["component"] == name).collect();
        assert!(!mine.is_empty(), "no sample of {name}");
        let seqs: Vec<u64> = mine.iter().map(|s| s["seq"].as_u64().unwrap()).collect();
        assert_eq!(
            seqs,
            (0..mine.len() as u64).collect::<Vec<_>>(),
            "{name}: every sample, in order"
        );
        for s in &mine[..mine.len() - 1] {
            assert!(
                s["window_s"].as_f64().unwrap() >= 0.9,
                "{name}: one a second: {s}"
            );
        }
        let last = mine.last().unwrap();
        assert_eq!(
            last["cycles_total"].as_u64(),
            Some(trials * (steps + 1)),
            "{name}: its last sample counts every cycle"
        );
        let summed: u64 = mine.iter().map(|s| s["cycles"].as_u64().unwrap()).sum();
        assert_eq!(summed, trials * (steps + 1), "{name}: the windows add up");
        assert_eq!(
            last["log_time"], last["stamp"]["virtual_ns"],
            "{name}: logged at its last cycle's virtual time"
        );
    }
    let inspect: Value = serde_json::from_str(&ok(
        lida()
            .arg("inspect")
            .arg(&file)
            .arg("--json")
            .output()
            .unwrap(),
        "lida inspect --json",
    ))
    .unwrap();
    let summary = inspect["metrics"].as_array().unwrap();
    assert_eq!(summary.len(), COMPONENTS.len(), "{summary:?}");
    for m in summary {
        assert_eq!(m["cycles"].as_u64(), Some(trials * (steps + 1)), "{m}");
        assert!(m["processing_p50_s"].as_f64().unwrap() > 0.0, "{m}");
    }
    let text = ok(
        lida().arg("inspect").arg(&file).output().unwrap(),
        "lida inspect",
    );
    assert!(text.contains("/lida/metrics ("), "{text}");
}
