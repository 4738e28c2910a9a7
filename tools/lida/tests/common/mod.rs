//! Helpers the `lida` binary's end-to-end tests share: where the checkout is, the binary as a
//! command, fresh run ids and free loopback endpoints (so parallel tests never collide), and
//! the processes of a run (so none outlives it).

#![allow(dead_code)]

pub mod argv;
pub mod logins;
pub mod results;
pub mod sshnet;

use std::path::PathBuf;
use std::process::{Command, Output};
use std::time::{Duration, Instant};

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The environment variable that names another `lida` binary for [`exe`]: run these tests
/// against another build, e.g. a baseline revision
/// (`LIDA_TEST_BIN=/tmp/baseline/lida-a58068f cargo nextest run -p lida --test first_hour`).
pub const TEST_BIN_VAR: &str = "LIDA_TEST_BIN";

/// The `lida` binary under test: this build's, or the one [`TEST_BIN_VAR`] names.
pub fn exe() -> PathBuf {
    match std::env::var_os(TEST_BIN_VAR) {
        Some(bin) if !bin.is_empty() => PathBuf::from(bin),
        _ => PathBuf::from(env!("CARGO_BIN_EXE_lida")),
    }
}

/// The environment variable that names another checkout for [`shipped`]: with
/// [`TEST_BIN_VAR`] naming a baseline's binary, the baseline's worktree (an older binary reads
/// only its own graph format and talks only to its own Python components).
pub const TEST_CHECKOUT_VAR: &str = "LIDA_TEST_CHECKOUT";

/// The checkout whose shipped files (configs, graphs, components, the Python package) the
/// binary under test runs with: this one ([`root`]), or the one [`TEST_CHECKOUT_VAR`] names.
/// Test fixtures always come from this one.
pub fn shipped() -> PathBuf {
    match std::env::var_os(TEST_CHECKOUT_VAR) {
        Some(dir) if !dir.is_empty() => PathBuf::from(dir),
        _ => root(),
    }
}

/// The `lida` binary ([`exe`]), run from the [`shipped`] checkout's root, logging errors only.
pub fn lida() -> Command {
    let mut c = Command::new(exe());
    // The Python components it starts import this checkout's lida_component, not an older
    // installed copy.
    c.current_dir(shipped())
        .env("RUST_LOG", "error")
        .env("PYTHONPATH", shipped().join("tools/python"));
    c
}

/// A run id no other test uses.
pub fn run_id(tag: &str) -> String {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .subsec_nanos();
    format!("t{}-{tag}-{nanos:x}", std::process::id())
}

/// A loopback TCP endpoint on a port that was free a moment ago.
pub fn free_endpoint() -> String {
    let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    format!("tcp/127.0.0.1:{}", l.local_addr().unwrap().port())
}

/// `zenohd` listening on the loopback `endpoint` (from [`free_endpoint`]), started and waited
/// for until it accepts TCP connections: a worker or sweep started before that fails to
/// connect. The caller kills and reaps it.
pub fn zenohd(endpoint: &str) -> std::process::Child {
    let child = Command::new("zenohd")
        .args(["-l", endpoint, "--no-multicast-scouting"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("zenohd is on the PATH");
    let address = endpoint.trim_start_matches("tcp/");
    let deadline = Instant::now() + Duration::from_secs(30);
    while std::net::TcpStream::connect(address).is_err() {
        assert!(
            Instant::now() < deadline,
            "zenohd did not listen on {endpoint}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    child
}

/// Waits up to 60 s for a launched run's trace at `path` to get its first line; fails the test
/// with `what` if it does not.
pub fn wait_for_trace(path: &std::path::Path, what: &str) {
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    while !std::fs::metadata(path).is_ok_and(|m| m.len() > 0) {
        assert!(std::time::Instant::now() < deadline, "{what}");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

/// The (trial, step, fsm, β) of each line of a trace file: what a Foxglove client of `--view`
/// hears on the FSMs' channels (`tests/python/view_client.py`).
pub fn trace_betas(path: &std::path::Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            serde_json::json!([v["trial"], v["step"], v["fsm"], v["beta"]])
        })
        .collect()
}

/// Reads a viewer's `stderr` (on a thread, to its end) until its `foxglove:
/// ws://127.0.0.1:PORT` line: the port, and the lines after it as they come.
pub fn viewer_port(
    stderr: impl std::io::Read + Send + 'static,
) -> (u16, std::sync::mpsc::Receiver<String>) {
    use std::io::BufRead;
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in std::io::BufReader::new(stderr)
            .lines()
            .map_while(Result::ok)
        {
            let _ = tx.send(line);
        }
    });
    let mut seen = Vec::new();
    loop {
        let line = rx
            .recv_timeout(Duration::from_secs(60))
            .unwrap_or_else(|_| panic!("no `foxglove:` line; stderr so far: {seen:?}"));
        if let Some(port) = line
            .strip_prefix("foxglove: ws://127.0.0.1:")
            .and_then(|p| p.parse().ok())
        {
            return (port, rx);
        }
        seen.push(line);
    }
}

/// The (trial, step) a live switch took effect at, from what `lida policy set` printed
/// ("every FSM: `constant` in force from trial T step S").
pub fn switched_at(said: &str) -> (u32, u32) {
    let stamp: Vec<u32> = said
        .rsplit("trial ")
        .next()
        .unwrap()
        .split(" step ")
        .map(|n| n.trim().parse().unwrap())
        .collect();
    (stamp[0], stamp[1])
}

/// The output port of each of the paper's nine components, as `component/port`.
pub const PORTS: [&str; 9] = [
    "environment/frame",
    "sensory_memory/data",
    "pam/percept",
    "csm/situation",
    "attention/coalition",
    "global_workspace/broadcast",
    "procedural_memory/behaviours",
    "action_selection/behaviour",
    "sms/output",
];

/// Runs `ip ARGS` (iproute2), failing the test with its stderr if it fails.
pub fn ip(args: &[&str]) {
    let out = Command::new("ip")
        .args(args)
        .output()
        .expect("iproute2 `ip` is installed");
    assert!(
        out.status.success(),
        "ip {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A Zenoh client config for the router at `endpoint` (no scouting).
pub fn zenoh_client(endpoint: &str) -> zenoh::Config {
    let mut config = zenoh::Config::default();
    for (key, value) in [
        ("mode", r#""client""#.to_owned()),
        ("scouting/multicast/enabled", "false".into()),
        ("connect/endpoints", format!(r#"["{endpoint}"]"#)),
    ] {
        config.insert_json5(key, &value).unwrap();
    }
    config
}

/// A client session of the router at `endpoint`, tried again until it is up (30 s at most).
pub fn zenoh_session(endpoint: &str) -> zenoh::Session {
    use zenoh::Wait;
    let config = zenoh_client(endpoint);
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        match zenoh::open(config.clone()).wait() {
            Ok(s) => return s,
            Err(e) => assert!(Instant::now() < deadline, "cannot reach the router: {e}"),
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Processes whose command line mentions `run`.
pub fn processes_of(run: &str) -> Vec<u32> {
    let mut pids = Vec::new();
    for entry in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        if let Ok(cmdline) = std::fs::read(entry.path().join("cmdline"))
            && String::from_utf8_lossy(&cmdline).contains(run)
        {
            pids.push(pid);
        }
    }
    pids
}

/// Waits up to 5 s for every process of `run` to end, and fails if one is left.
pub fn assert_no_orphans(run: &str) {
    let deadline = Instant::now() + Duration::from_secs(5);
    while !processes_of(run).is_empty() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(50));
    }
    assert_eq!(
        processes_of(run),
        Vec::<u32>::new(),
        "processes of run {run} outlived it"
    );
}

/// The standard output of a command that must have succeeded (else its stderr in the failure).
pub fn ok(out: Output, what: &str) -> String {
    assert!(
        out.status.success(),
        "{what}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}
