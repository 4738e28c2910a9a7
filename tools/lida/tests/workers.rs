//! `lida sweep --workers` and `lida worker` end to end: through `zenohd` on loopback, two
//! workers (one sent garbage first) give a database whose rows equal a local sweep's; across three network namespaces
//! (`zenohd` and the sweep on the first, a worker on each of the others, joined by veth pairs),
//! with one worker SIGKILLed mid-sweep, they still do, its runs in flight done by the other.
//! Needs `zenohd` on the PATH; the namespace test needs root and iproute2 (CI has both). Every
//! process, namespace and veth pair is removed at the end, also when a test fails.

mod common;

use common::ip;

use common::results::{SAME_ROWS, rows};
use common::{free_endpoint, lida, root, run_id};
use rusqlite::{Connection, OpenFlags};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStderr, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use zenoh::Wait;

fn count_runs(db: &Path) -> i64 {
    let Ok(conn) = Connection::open_with_flags(db, OpenFlags::SQLITE_OPEN_READ_ONLY) else {
        return 0;
    };
    conn.query_row("SELECT COUNT(*) FROM runs", [], |r| r.get(0))
        .unwrap_or(0)
}

/// A sweep of 12 runs (two agents × two initial Q values × three seeds) of `steps` steps
/// per trial, written to `dir`.
fn sweep_file(dir: &Path, steps: u32) -> PathBuf {
    let file = dir.join("workers.toml");
    std::fs::write(
        &file,
        format!(
            "name = \"workers\"\n\
             agents = [\"agent_configs/dynamic.toml\", \"agent_configs/constant_0.5.toml\"]\n\
             worlds = [\"world_configs/paper_arena.toml\"]\n\
             seeds = [4, 1, 7]\ntrials = 2\nsteps = {steps}\n\
             [[axis]]\npath = \"agent:sms.initial_q\"\nvalues = [0.0, 0.5]\n"
        ),
    )
    .unwrap();
    file
}

/// The local sweep of `file` into `out`: the reference.
fn local_sweep(file: &Path, out: &Path) -> PathBuf {
    let status = lida()
        .arg("sweep")
        .arg(file)
        .arg("--out")
        .arg(out)
        .stdout(Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());
    out.join("results.sqlite")
}

fn assert_same_rows(got: &Path, want: &Path) {
    for sql in SAME_ROWS {
        let (got, want) = (rows(got, sql), rows(want, sql));
        assert!(!want.is_empty(), "{sql}");
        assert_eq!(got, want, "{sql}");
    }
    assert_eq!(rows(got, "SELECT * FROM runs").len(), 12);
}

/// Reads a worker's stderr until it says it serves (its token is then declared); the lines
/// after that, as they come.
fn wait_serving(stderr: ChildStderr) -> Arc<Mutex<Vec<String>>> {
    let mut lines = BufReader::new(stderr).lines();
    let line = lines.next().expect("the worker says it serves").unwrap();
    assert!(line.contains("slot(s), connected to"), "{line}");
    // Keep draining, so the worker never blocks on a full pipe.
    let later = Arc::new(Mutex::new(Vec::new()));
    let keep = later.clone();
    std::thread::spawn(move || {
        for line in lines.map_while(Result::ok) {
            keep.lock().unwrap().push(line);
        }
    });
    later
}

/// Processes the test started, killed and reaped at the end.
#[derive(Default)]
struct Children(Vec<Child>);

impl Drop for Children {
    fn drop(&mut self) {
        for child in &mut self.0 {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

#[test]
fn two_workers_through_zenohd_on_loopback_give_the_rows_of_a_local_sweep() {
    let dir = tempfile::tempdir().unwrap();
    let file = sweep_file(dir.path(), 150);
    let want = local_sweep(&file, &dir.path().join("local"));
    let router = free_endpoint();
    let tag = run_id("workers");
    let mut children = Children::default();
    children.0.push(common::zenohd(&router));
    let mut logs = Vec::new();
    for k in 0..2 {
        let mut worker = lida()
            .args(["worker", "--connect", &router, "--jobs", "1"])
            .args(["--name", &format!("{tag}-w{k}")])
            .env("RUST_LOG", "warn,zenoh=error")
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        logs.push(wait_serving(worker.stderr.take().unwrap()));
        children.0.push(worker);
    }
    // Garbage on a worker's job key: logged and dropped, the worker serves on.
    let session = zenoh::open(common::zenoh_client(&router)).wait().unwrap();
    let job_key = format!("lida/sweep/job/{tag}-w0");
    session.put(&job_key, "{ not a job").wait().unwrap();
    let out = dir.path().join("remote");
    let sweep = lida()
        .arg("sweep")
        .arg(&file)
        .arg("--out")
        .arg(&out)
        .args(["--connect", &router, "--workers", "--wait-workers", "20"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&sweep.stderr);
    assert!(sweep.status.success(), "{err}");
    for k in 0..2 {
        assert!(
            err.contains(&format!("`{tag}-w{k}` ")),
            "both worked: {err}"
        );
    }
    assert_same_rows(&out.join("results.sqlite"), &want);
    let logged = logs[0].lock().unwrap().join("\n");
    assert!(
        logged.contains(&format!("cannot decode the message on `{job_key}`")),
        "{logged}"
    );
    drop(children);
    common::assert_no_orphans(&tag);
}

#[test]
fn a_sweep_without_workers_stops_naming_the_router_and_keeps_its_database() {
    let dir = tempfile::tempdir().unwrap();
    let file = sweep_file(dir.path(), 20);
    let router = free_endpoint();
    let mut children = Children::default();
    children.0.push(common::zenohd(&router));
    let out = dir.path().join("remote");
    let sweep = lida()
        .arg("sweep")
        .arg(&file)
        .arg("--out")
        .arg(&out)
        .args(["--connect", &router, "--workers", "--wait-workers", "1"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&sweep.stderr);
    assert_eq!(sweep.status.code(), Some(1), "{err}");
    assert!(
        err.contains("no live worker on") && err.contains(&router),
        "{err}"
    );
    assert!(err.contains("12 runs left"), "{err}");
    assert_eq!(
        rows(&out.join("results.sqlite"), "SELECT * FROM cells").len(),
        4
    );
}

/// Three namespaces: `<tag>a` joined to `<tag>b` (10.197.<n>.0/24) and to `<tag>c`
/// (10.198.<n>.0/24) by veth pairs; a holds .1 of both, b and c hold .2 of theirs.
struct Hosts {
    names: [String; 3],
    children: Children,
}

impl Hosts {
    fn new() -> Self {
        let n = std::process::id() % 250 + 1;
        let tag = format!("lidw{}", std::process::id() % 100_000);
        let names = ["a", "b", "c"].map(|h| format!("{tag}{h}"));
        let hosts = Self {
            names: names.clone(),
            children: Children::default(),
        };
        for ns in &names {
            ip(&["netns", "add", ns]);
            ip(&["-n", ns, "link", "set", "lo", "up"]);
        }
        for (far, net) in [(&names[1], 197), (&names[2], 198)] {
            let (near_dev, far_dev) = (format!("{far}x"), format!("{far}y"));
            ip(&[
                "link", "add", &near_dev, "type", "veth", "peer", "name", &far_dev,
            ]);
            ip(&["link", "set", &near_dev, "netns", &names[0]]);
            ip(&["link", "set", &far_dev, "netns", far]);
            for (ns, dev, host) in [(&names[0], &near_dev, 1), (far, &far_dev, 2)] {
                let address = format!("10.{net}.{n}.{host}/24");
                ip(&["-n", ns, "addr", "add", &address, "dev", dev]);
                ip(&["-n", ns, "link", "set", dev, "up"]);
            }
        }
        hosts
    }

    /// Host a's address on the link to host `k` (1 or 2).
    fn router_for(k: usize) -> String {
        let n = std::process::id() % 250 + 1;
        format!("tcp/10.{}.{n}.1:7447", 196 + k)
    }

    fn spawn(&mut self, host: usize, program: &str, args: &[&str], stderr: Stdio) -> &mut Child {
        let child = Command::new("ip")
            .args(["netns", "exec", &self.names[host], program])
            .args(args)
            .current_dir(root())
            .env("RUST_LOG", "error")
            .stdout(Stdio::null())
            .stderr(stderr)
            .spawn()
            .unwrap();
        self.children.0.push(child);
        self.children.0.last_mut().unwrap()
    }
}

impl Hosts {
    /// Waits until `endpoint` (`tcp/IP:PORT`) accepts a TCP connection from `host`.
    fn wait_listening(&self, host: usize, endpoint: &str) {
        let (ip, port) = endpoint.trim_start_matches("tcp/").split_once(':').unwrap();
        let probe = format!("exec 3<>/dev/tcp/{ip}/{port}");
        let deadline = Instant::now() + Duration::from_secs(30);
        while !Command::new("ip")
            .args(["netns", "exec", &self.names[host], "bash", "-c", &probe])
            .stderr(Stdio::null())
            .status()
            .unwrap()
            .success()
        {
            assert!(
                Instant::now() < deadline,
                "zenohd did not listen on {endpoint}"
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

impl Drop for Hosts {
    fn drop(&mut self) {
        for child in &mut self.children.0 {
            let _ = child.kill();
            let _ = child.wait();
        }
        for ns in &self.names {
            let _ = Command::new("ip").args(["netns", "del", ns]).status();
        }
    }
}

#[test]
fn workers_on_two_hosts_one_sigkilled_mid_sweep_give_the_rows_of_a_local_sweep() {
    let dir = tempfile::tempdir().unwrap();
    let file = sweep_file(dir.path(), 1500);
    let want = local_sweep(&file, &dir.path().join("local"));
    let lida = env!("CARGO_BIN_EXE_lida");
    let tag = run_id("netw");
    let mut hosts = Hosts::new();
    let (to_b, to_c) = (Hosts::router_for(1), Hosts::router_for(2));
    let zenohd = ["-l", &to_b, "-l", &to_c, "--no-multicast-scouting"];
    hosts.spawn(0, "zenohd", &zenohd, Stdio::null());
    hosts.wait_listening(1, &to_b);
    hosts.wait_listening(2, &to_c);
    let names = [format!("{tag}-b"), format!("{tag}-c")];
    // Worker b has two slots, so it has a run in flight whenever it is killed (until the end).
    for (host, router, slots) in [(1, &to_b, "2"), (2, &to_c, "1")] {
        let args = ["worker", "--connect", router, "--jobs", slots, "--name"];
        let name = names[host - 1].as_str();
        let worker = hosts.spawn(host, lida, &[&args[..], &[name]].concat(), Stdio::piped());
        wait_serving(worker.stderr.take().unwrap());
    }
    let out = dir.path().join("remote");
    let db = out.join("results.sqlite");
    let args = [
        "sweep",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--connect",
        &to_b,
        "--workers",
        "--wait-workers",
        "30",
    ];
    let sweep = hosts.spawn(0, lida, &args, Stdio::piped());
    let mut err = sweep.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut text = String::new();
        std::io::Read::read_to_string(&mut err, &mut text).unwrap();
        text
    });
    let watchdog = Instant::now() + Duration::from_secs(300);
    while count_runs(&db) < 3 {
        assert!(Instant::now() < watchdog, "no runs written in time");
        std::thread::sleep(Duration::from_millis(20));
    }
    let before = count_runs(&db);
    hosts.children.0[1].kill().unwrap(); // worker b, SIGKILL
    let sweep = hosts.children.0.last_mut().unwrap();
    let status = loop {
        if let Some(status) = sweep.try_wait().unwrap() {
            break status;
        }
        assert!(Instant::now() < watchdog, "the sweep did not finish");
        std::thread::sleep(Duration::from_millis(50));
    };
    let err = reader.join().unwrap();
    assert!(status.success(), "{err}");
    assert!(
        before < 12,
        "killed mid-sweep, not at its end ({before} runs)"
    );
    let gone = format!("worker `{}` is gone: its ", names[0]);
    let lost: usize = err
        .split_once(&gone)
        .and_then(|(_, rest)| rest.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("the sweep saw worker b go: {err}"));
    assert!(lost >= 1, "worker b had runs in flight: {err}");
    let by_c = format!("`{}` ", names[1]);
    assert!(err.contains(&by_c), "worker c did runs: {err}");
    assert_same_rows(&db, &want);
    drop(hosts);
    common::assert_no_orphans(&tag);
}
