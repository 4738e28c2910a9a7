//! Across machines: two hosts as network namespaces joined by a veth pair, `zenohd` on the
//! first, the environment on the first and every agent module on the second. The run equals
//! `lida run` with the same seed: through a plain router; through one with logins and an
//! access-control list (`examples/zenoh/router.json5`: strangers refused, a viewer watches but
//! cannot put), also over TLS; across a 3 s link drop; and a partition longer than
//! `--peer-timeout` stops the run naming the unreachable components. Needs root and iproute2
//! (CI runs as root), `zenohd` on the PATH (`.ci/run` installs it), `openssl` and Python's
//! eclipse-zenoh. The namespaces, the veth pair and every process are removed at the end, also
//! when the test fails.

mod common;

use common::ip;

use common::logins::Logins;
use common::{root, run_id};
use std::io::{BufRead, BufReader, Lines};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, Command, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

/// Host pairs made by this test process (each pair's names must be unique on the machine).
static PAIRS: AtomicU32 = AtomicU32::new(0);

/// Two namespaces `<tag>a` and `<tag>b` with 10.199.<n>.1 and .2 on a veth pair.
struct Hosts {
    a: String,
    b: String,
    /// The veth end in `a`.
    va: String,
    addr_a: String,
    children: Vec<Child>,
    /// The command the launcher printed for host b (program, arguments).
    remote: Option<(String, Vec<String>)>,
}

impl Hosts {
    fn new() -> Self {
        let id = std::process::id() % 10_000 * 10 + PAIRS.fetch_add(1, Ordering::Relaxed);
        let n = id % 250 + 1;
        let tag = format!("lida{id}");
        let (a, b) = (format!("{tag}a"), format!("{tag}b"));
        let (va, vb) = (format!("{tag}va"), format!("{tag}vb"));
        let hosts = Self {
            a: a.clone(),
            b: b.clone(),
            va: va.clone(),
            addr_a: format!("10.199.{n}.1"),
            children: Vec::new(),
            remote: None,
        };
        ip(&["netns", "add", &a]);
        ip(&["netns", "add", &b]);
        ip(&["link", "add", &va, "type", "veth", "peer", "name", &vb]);
        ip(&["link", "set", &va, "netns", &a]);
        ip(&["link", "set", &vb, "netns", &b]);
        ip(&[
            "-n",
            &a,
            "addr",
            "add",
            &format!("10.199.{n}.1/24"),
            "dev",
            &va,
        ]);
        ip(&[
            "-n",
            &b,
            "addr",
            "add",
            &format!("10.199.{n}.2/24"),
            "dev",
            &vb,
        ]);
        for (ns, dev) in [(&a, &va), (&b, &vb)] {
            ip(&["-n", ns, "link", "set", dev, "up"]);
            ip(&["-n", ns, "link", "set", "lo", "up"]);
        }
        hosts
    }

    fn spawn(&mut self, ns: &str, program: &str, args: &[String], stdout: Stdio) -> &mut Child {
        self.spawn_with(ns, program, args, stdout, Stdio::inherit())
    }

    fn spawn_with(
        &mut self,
        ns: &str,
        program: &str,
        args: &[String],
        stdout: Stdio,
        stderr: Stdio,
    ) -> &mut Child {
        let child = Command::new("ip")
            .args(["netns", "exec", ns, program])
            .args(args)
            .current_dir(root())
            .env("RUST_LOG", "error")
            .stdout(stdout)
            .stderr(stderr)
            .spawn()
            .unwrap();
        self.children.push(child);
        self.children.last_mut().unwrap()
    }

    /// Takes the veth link between the hosts down or up.
    fn link(&self, up: bool) {
        let state = if up { "up" } else { "down" };
        ip(&["-n", &self.a, "link", "set", &self.va, state]);
    }

    /// Starts `zenohd` on host a with `examples/zenoh/router.json5` (logins from `users`, the
    /// ACL) and waits until it listens; returns its endpoint.
    fn secure_router(&mut self, users: &Path) -> String {
        let router = format!("tcp/{}:7447", self.addr_a);
        let args = [
            "-c".to_string(),
            "examples/zenoh/router.json5".into(),
            format!(
                "--cfg=transport/auth/usrpwd/dictionary_file:{:?}",
                users.display().to_string()
            ),
            format!("--cfg=listen/endpoints:[{:?}]", router),
        ];
        let a = self.a.clone();
        self.spawn(&a, "zenohd", &args, Stdio::null());
        self.wait_for_port(7447);
        router
    }

    /// Starts `zenohd` on host a as [`Hosts::secure_router`] does, listening on TLS only with
    /// the key and certificate in `tls` (`router-key.pem`, `router-cert.pem`); returns its
    /// endpoint.
    fn secure_tls_router(&mut self, users: &Path, tls: &Path) -> String {
        let router = format!("tls/{}:7448", self.addr_a);
        let file = |name: &str| format!("{:?}", tls.join(name).display().to_string());
        let args = [
            "-c".to_string(),
            "examples/zenoh/router.json5".into(),
            format!(
                "--cfg=transport/auth/usrpwd/dictionary_file:{:?}",
                users.display().to_string()
            ),
            format!("--cfg=listen/endpoints:[{:?}]", router),
            format!(
                "--cfg=transport/link/tls/listen_private_key:{}",
                file("router-key.pem")
            ),
            format!(
                "--cfg=transport/link/tls/listen_certificate:{}",
                file("router-cert.pem")
            ),
        ];
        let a = self.a.clone();
        self.spawn(&a, "zenohd", &args, Stdio::null());
        self.wait_for_port(7448);
        router
    }

    /// Waits until something listens on `port` of host a.
    fn wait_for_port(&self, port: u16) {
        let deadline = Instant::now() + Duration::from_secs(30);
        let probe = format!("exec 3<>/dev/tcp/{}/{port}", self.addr_a);
        while !Command::new("ip")
            .args(["netns", "exec", &self.a, "bash", "-c", &probe])
            .stderr(Stdio::null())
            .status()
            .unwrap()
            .success()
        {
            assert!(Instant::now() < deadline, "zenohd did not listen");
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// Starts `lida launch` on host a with the environment there and every agent module on
    /// host b (started from the command the launcher prints); returns the launcher's index
    /// and the rest of its standard output.
    fn launch_two_hosts(
        &mut self,
        args: &[String],
        stderr: Stdio,
    ) -> (usize, Lines<BufReader<ChildStdout>>) {
        let placement = std::env::temp_dir().join(format!("lida-{}-two_hosts.toml", self.a));
        std::fs::write(&placement, TWO_HOSTS).unwrap();
        let mut launch_args: Vec<String> = ["launch", "--json", "--placement"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        launch_args.push(placement.display().to_string());
        launch_args.extend_from_slice(args);
        let a = self.a.clone();
        let lida = env!("CARGO_BIN_EXE_lida");
        let launcher = self.spawn_with(&a, lida, &launch_args, Stdio::piped(), stderr);
        let mut lines = BufReader::new(launcher.stdout.take().unwrap()).lines();
        let index = self.children.len() - 1;
        // The launcher prints the command for the other host first.
        let command = lines.next().unwrap().unwrap();
        let remote = command
            .strip_prefix("on host agent-host: ")
            .unwrap_or_else(|| panic!("{command}"));
        let mut words = remote.split_whitespace().map(str::to_owned);
        let program = words.next().unwrap();
        let args: Vec<String> = words.collect();
        assert!(
            args.contains(&"zenoh".to_string()),
            "frames go over Zenoh across hosts: {remote}"
        );
        self.remote = Some((program, args));
        self.start_remote();
        (index, lines)
    }

    /// Starts (again) on host b the command the launcher printed for it.
    fn start_remote(&mut self) {
        let (program, args) = self.remote.clone().expect("a two-host launch");
        let b = self.b.clone();
        self.spawn(&b, &program, &args, Stdio::null());
    }

    /// Waits up to `seconds` for child `index` to exit; its status.
    fn wait(&mut self, index: usize, seconds: u64) -> std::process::ExitStatus {
        let deadline = Instant::now() + Duration::from_secs(seconds);
        loop {
            if let Some(status) = self.children[index].try_wait().unwrap() {
                return status;
            }
            assert!(Instant::now() < deadline, "the two-host run did not finish");
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Whether child `index` still runs.
    fn running(&mut self, index: usize) -> bool {
        self.children[index].try_wait().unwrap().is_none()
    }
}

/// The environment on the launcher's host, every agent module on `agent-host`.
const TWO_HOSTS: &str = "[[process]]\ncomponents = [\"environment\"]\n\n[[process]]\ncomponents = [\"sensory_memory\", \"pam\", \"csm\", \"attention\", \"global_workspace\", \"procedural_memory\", \"action_selection\", \"sms\"]\nhost = \"agent-host\"\n";

/// A test CA in `dir` (`ca.pem`) and the router's key and certificate for `address`, signed by
/// it (`router-key.pem`, `router-cert.pem`), made with `openssl`.
fn tls_files(dir: &Path, address: &str) {
    let openssl = |args: &[&str]| {
        let out = Command::new("openssl")
            .args(args)
            .current_dir(dir)
            .output()
            .expect("openssl is installed");
        assert!(
            out.status.success(),
            "openssl {args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    let (days, rsa) = (["-days", "2"], ["-newkey", "rsa:2048", "-nodes"]);
    openssl(
        &[
            &["req", "-x509"][..],
            &rsa,
            &days,
            &["-keyout", "ca.key", "-out", "ca.pem"],
            &["-subj", "/CN=lida test CA"],
        ]
        .concat(),
    );
    openssl(
        &[
            &["req"][..],
            &rsa,
            &[
                "-keyout",
                "router-key.pem",
                "-out",
                "router.csr",
                "-subj",
                "/CN=router",
            ],
        ]
        .concat(),
    );
    std::fs::write(
        dir.join("san.ext"),
        format!("subjectAltName=IP:{address}\n"),
    )
    .unwrap();
    openssl(
        &[
            &[
                "x509",
                "-req",
                "-in",
                "router.csr",
                "-CA",
                "ca.pem",
                "-CAkey",
                "ca.key",
            ][..],
            &[
                "-CAcreateserial",
                "-out",
                "router-cert.pem",
                "-extfile",
                "san.ext",
            ],
            &days,
        ]
        .concat(),
    );
}

/// `lida run --json` with `args` (and `--trace trace`): the report every placement must give.
fn reference(args: &[&str], trace: &Path) -> serde_json::Value {
    let out = Command::new(env!("CARGO_BIN_EXE_lida"))
        .args(["run", "--json", "--trace"])
        .arg(trace)
        .args(args)
        .current_dir(root())
        .output()
        .unwrap();
    assert!(out.status.success());
    serde_json::from_slice(&out.stdout).unwrap()
}

/// The arguments of a two-host launch of `protocol` through a secure router on host a, as
/// user `lida`, as run `<tag>`, its trace at `got.jsonl` in `dir` (returned too).
fn secure_launch(
    hosts: &mut Hosts,
    dir: &Path,
    protocol: &[&str],
    tag: &str,
) -> (Vec<String>, PathBuf) {
    let logins = Logins::write(dir);
    let router = hosts.secure_router(&logins.users);
    let trace = dir.join("got.jsonl");
    let mut args = strings(protocol);
    args.extend(strings(&["--run-id", &run_id(tag), "--connect", &router]));
    args.extend(["--zenoh-config".into(), logins.lida.display().to_string()]);
    args.extend(["--trace".into(), trace.display().to_string()]);
    (args, trace)
}

/// Strings to a command line.
fn strings(words: &[&str]) -> Vec<String> {
    words.iter().map(|w| w.to_string()).collect()
}

/// The report a launcher printed (the rest of its standard output).
fn report(lines: Lines<BufReader<ChildStdout>>) -> serde_json::Value {
    let text: String = lines.map(|l| l.unwrap()).collect::<Vec<_>>().join("\n");
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{e}: {text}"))
}

impl Drop for Hosts {
    fn drop(&mut self) {
        for child in &mut self.children {
            let _ = child.kill();
            let _ = child.wait();
        }
        let _ = Command::new("ip").args(["netns", "del", &self.a]).status();
        let _ = Command::new("ip").args(["netns", "del", &self.b]).status();
    }
}

#[test]
fn environment_and_agent_on_two_hosts_through_zenohd_give_the_same_run() {
    let dir = tempfile::tempdir().unwrap();
    let protocol = ["--seed", "5", "--trials", "2", "--steps", "60"];
    let want = reference(&protocol, &dir.path().join("want.jsonl"));
    let mut hosts = Hosts::new();
    let router = format!("tcp/{}:7447", hosts.addr_a);
    let zenohd = [
        "-l".to_string(),
        router.clone(),
        "--no-multicast-scouting".into(),
    ];
    hosts.spawn(&hosts.a.clone(), "zenohd", &zenohd, Stdio::null());
    hosts.wait_for_port(7447);
    let mut args = strings(&protocol);
    args.extend(["--connect".into(), router]);
    let (launcher, lines) = hosts.launch_two_hosts(&args, Stdio::inherit());
    let got = report(lines);
    let status = hosts.wait(launcher, 60);
    assert!(status.success(), "launcher: {status}");
    assert_eq!(
        got, want,
        "two hosts through zenohd give the same run as one process"
    );
}

#[test]
fn nodes_log_in_as_lida_strangers_are_refused_and_a_viewer_watches_but_cannot_put() {
    // The viewer watches twice: `lida topic echo`, and `lida view` with a Foxglove client.
    let lida = env!("CARGO_BIN_EXE_lida");
    let dir = tempfile::tempdir().unwrap();
    let protocol = ["--seed", "5", "--trials", "2", "--steps", "300"];
    let want = reference(&protocol, &dir.path().join("want.jsonl"));
    let mut hosts = Hosts::new();
    let logins = Logins::write(dir.path());
    let router = hosts.secure_router(&logins.users);
    // No credentials, or a wrong password: refused at the handshake.
    for config in [None, Some(&logins.wrong)] {
        let mut args = strings(&["netns", "exec", &hosts.b, lida, "topic", "list"]);
        args.extend(["--connect".into(), router.clone()]);
        if let Some(path) = config {
            args.extend(["--zenoh-config".into(), path.display().to_string()]);
        }
        let out = Command::new("ip").args(&args).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && stderr.contains("connecting to"),
            "a client without valid credentials ({config:?}) was let in: {stderr}"
        );
    }
    let run = run_id("acl");
    let b = hosts.b.clone();
    let viewer = logins.viewer.display().to_string();
    let sms_key = format!("lida/{run}/sms/output");
    let echo = strings(&[
        "topic",
        "echo",
        &sms_key,
        "--count",
        "5",
        "--connect",
        &router,
        "--zenoh-config",
        &viewer,
    ]);
    hosts.spawn(&b, lida, &echo, Stdio::piped());
    let echo_index = hosts.children.len() - 1;
    let script = root().join("tests/python/forge_as_viewer.py");
    let forge = [
        script.display().to_string(),
        router.clone(),
        run.clone(),
        viewer.clone(),
        logins.lida.display().to_string(),
    ];
    // `lida view` as the viewer, and a Foxglove client of it, on host b.
    // With --view-wait it subscribes to the run once the client has subscribed to it.
    let view = strings(&[
        "view",
        "--run-id",
        &run,
        "--connect",
        &router,
        "--port",
        "0",
    ]);
    let view = [view, strings(&["--view-wait", "--zenoh-config", &viewer])].concat();
    let stderr = hosts
        .spawn_with(&b, lida, &view, Stdio::null(), Stdio::piped())
        .stderr
        .take()
        .unwrap();
    let (port, said) = common::viewer_port(stderr);
    let client = root()
        .join("tests/python/view_client.py")
        .display()
        .to_string();
    hosts.spawn(&b, "python3", &[client, port.to_string()], Stdio::piped());
    let client_index = hosts.children.len() - 1;
    // Subscribed to the run once it says so (after "waiting for a Foxglove client").
    let mut lines = Vec::new();
    while !lines
        .last()
        .is_some_and(|l: &String| l.starts_with("viewing run"))
    {
        match said.recv_timeout(Duration::from_secs(60)) {
            Ok(line) => lines.push(line),
            Err(e) => panic!("lida view as the viewer ({e}): {lines:?}"),
        }
    }
    let forger = hosts.spawn(&b, "python3", &forge, Stdio::piped());
    let mut forged = BufReader::new(forger.stdout.take().unwrap()).lines();
    assert_eq!(forged.next().unwrap().unwrap(), "ready");
    let trace = dir.path().join("got.jsonl");
    let mut args = strings(&protocol);
    args.extend(strings(&["--run-id", &run, "--connect", &router]));
    args.extend(["--zenoh-config".into(), logins.lida.display().to_string()]);
    args.extend(["--trace".into(), trace.display().to_string()]);
    let (launcher, lines) = hosts.launch_two_hosts(&args, Stdio::inherit());
    let got = report(lines);
    let status = hosts.wait(launcher, 120);
    assert!(status.success(), "launcher: {status}");
    assert_eq!(got, want, "an authenticated two-host run is the same run");
    assert_eq!(
        std::fs::read(&trace).unwrap(),
        std::fs::read(dir.path().join("want.jsonl")).unwrap(),
        "the viewer's forgeries changed the trace"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&forged.next().unwrap().unwrap()).unwrap();
    eprintln!("the viewer's forgeries: {summary}");
    assert!(summary["sent"].as_u64().unwrap() > 0, "{summary}");
    assert!(summary["genuine"].as_u64().unwrap() > 0, "{summary}");
    assert_eq!(
        summary["forged_seen"], 0,
        "the router let the viewer's puts through: {summary}"
    );
    assert!(hosts.wait(echo_index, 10).success());
    let mut echoed = String::new();
    std::io::Read::read_to_string(
        hosts.children[echo_index].stdout.as_mut().unwrap(),
        &mut echoed,
    )
    .unwrap();
    assert_eq!(echoed.lines().count(), 5, "{echoed}");
    // The viewer's `lida view` joined through the ACL and showed every β of the run.
    assert!(hosts.wait(client_index, 30).success(), "view_client.py");
    let mut heard = String::new();
    std::io::Read::read_to_string(
        hosts.children[client_index].stdout.as_mut().unwrap(),
        &mut heard,
    )
    .unwrap();
    let heard: serde_json::Value = serde_json::from_str(&heard).unwrap();
    let betas = common::trace_betas(&trace);
    assert!(!betas.is_empty());
    assert_eq!(
        heard["beta"],
        serde_json::Value::Array(betas),
        "what the viewer heard"
    );
    assert!(
        echoed.lines().all(|l| l.starts_with(&sms_key)),
        "the viewer sees the run: {echoed}"
    );
}

#[test]
fn a_three_second_link_drop_pauses_a_lockstep_run_that_then_loses_no_step() {
    let dir = tempfile::tempdir().unwrap();
    let protocol = ["--seed", "5", "--trials", "2", "--steps", "600"];
    let want = reference(&protocol, &dir.path().join("want.jsonl"));
    let mut hosts = Hosts::new();
    let (args, trace) = secure_launch(&mut hosts, dir.path(), &protocol, "drop");
    let (launcher, lines) = hosts.launch_two_hosts(&args, Stdio::inherit());
    // Mid-run: the trace has its first lines.
    let deadline = Instant::now() + Duration::from_secs(60);
    while std::fs::metadata(&trace).map_or(0, |m| m.len()) == 0 {
        assert!(Instant::now() < deadline, "the run did not start");
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(
        hosts.running(launcher),
        "the run ended before the link drop"
    );
    hosts.link(false);
    std::thread::sleep(Duration::from_secs(3));
    let paused = hosts.running(launcher);
    hosts.link(true);
    assert!(paused, "the run ended while its hosts were apart");
    let got = report(lines);
    let status = hosts.wait(launcher, 120);
    assert!(status.success(), "launcher: {status}");
    assert_eq!(got, want, "the run after the link drop is the same run");
    assert_eq!(
        std::fs::read(&trace).unwrap(),
        std::fs::read(dir.path().join("want.jsonl")).unwrap(),
        "the link drop lost or repeated a step"
    );
}

#[test]
fn hosts_apart_longer_than_the_peer_timeout_stop_the_run_naming_the_unreachable_components() {
    let dir = tempfile::tempdir().unwrap();
    let mut hosts = Hosts::new();
    let protocol = ["--seed", "5", "--trials", "2", "--steps", "5000"];
    let (mut args, trace) = secure_launch(&mut hosts, dir.path(), &protocol, "apart");
    args.extend(strings(&["--peer-timeout", "4"]));
    let (launcher, _lines) = hosts.launch_two_hosts(&args, Stdio::piped());
    let deadline = Instant::now() + Duration::from_secs(60);
    while std::fs::metadata(&trace).map_or(0, |m| m.len()) == 0 {
        assert!(Instant::now() < deadline, "the run did not start");
        std::thread::sleep(Duration::from_millis(5));
    }
    hosts.link(false);
    let status = hosts.wait(launcher, 40);
    hosts.link(true);
    let mut stderr = String::new();
    std::io::Read::read_to_string(
        hosts.children[launcher].stderr.as_mut().unwrap(),
        &mut stderr,
    )
    .unwrap();
    assert!(!status.success(), "the run went on without its agent");
    assert!(
        stderr.contains("unreachable") && stderr.contains("4 s"),
        "{stderr}"
    );
    for component in ["sensory_memory", "pam", "sms"] {
        assert!(stderr.contains(component), "{component} named: {stderr}");
    }
    assert!(
        !stderr.contains("environment,") && !stderr.contains(": environment"),
        "the environment's host was reachable: {stderr}"
    );
}

#[test]
fn a_restart_enabled_run_waits_for_hosts_apart_past_the_peer_timeout_and_loses_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let protocol = ["--seed", "5", "--trials", "3", "--steps", "400"];
    let want = reference(&protocol, &dir.path().join("want.jsonl"));
    let mut hosts = Hosts::new();
    let (mut args, trace) = secure_launch(&mut hosts, dir.path(), &protocol, "rejoin");
    args.extend(strings(&[
        "--peer-timeout",
        "2",
        "--restart",
        "--ready-timeout",
        "60",
    ]));
    args.extend(strings(&[
        "--state-dir",
        dir.path().join("state").to_str().unwrap(),
    ]));
    let (launcher, lines) = hosts.launch_two_hosts(&args, Stdio::piped());
    // In the second trial, the hosts go apart for longer than the peer timeout: the agent's
    // nodes take the launcher for gone and exit, the launcher waits for them.
    let deadline = Instant::now() + Duration::from_secs(60);
    while std::fs::read_to_string(&trace).map_or(0, |t| t.lines().count()) < 150 {
        assert!(
            Instant::now() < deadline,
            "the run did not reach its second trial"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    hosts.link(false);
    std::thread::sleep(Duration::from_secs(5));
    hosts.link(true);
    // Host b's operator starts its command again.
    hosts.start_remote();
    let got = report(lines);
    let status = hosts.wait(launcher, 120);
    let mut stderr = String::new();
    std::io::Read::read_to_string(
        hosts.children[launcher].stderr.as_mut().unwrap(),
        &mut stderr,
    )
    .unwrap();
    assert!(status.success(), "launcher: {status}: {stderr}");
    assert!(
        stderr.contains("waiting up to 60 s") && stderr.contains("agent-host"),
        "{stderr}"
    );
    assert!(
        stderr.contains("rewinding to the start of trial"),
        "{stderr}"
    );
    assert_eq!(got, want, "the rejoined run's report");
    assert!(
        std::fs::read(&trace).unwrap() == std::fs::read(dir.path().join("want.jsonl")).unwrap(),
        "the rejoined run's trace"
    );
}

#[test]
fn an_authenticated_two_host_run_over_tls_is_the_same_run() {
    let dir = tempfile::tempdir().unwrap();
    let protocol = ["--seed", "5", "--trials", "2", "--steps", "60"];
    let want = reference(&protocol, &dir.path().join("want.jsonl"));
    let mut hosts = Hosts::new();
    let logins = Logins::write(dir.path());
    tls_files(dir.path(), &hosts.addr_a.clone());
    let router = hosts.secure_tls_router(&logins.users, dir.path());
    // The lida user's client config with the CA that signed the router's certificate.
    let ca = dir.path().join("ca.pem").display().to_string();
    let lida = std::fs::read_to_string(&logins.lida).unwrap();
    let tls_client = dir.path().join("lida-tls.json5");
    std::fs::write(
        &tls_client,
        lida.replacen(
            "link: {",
            &format!("link: {{ tls: {{ root_ca_certificate: {ca:?} }},"),
            1,
        ),
    )
    .unwrap();
    // Without the CA the router's certificate is not trusted: no session.
    let lida_exe = env!("CARGO_BIN_EXE_lida");
    let mut list = strings(&["netns", "exec", &hosts.b, lida_exe, "topic", "list"]);
    list.extend(strings(&["--connect", &router, "--zenoh-config"]));
    let out = Command::new("ip")
        .args(&list)
        .arg(&logins.lida)
        .output()
        .unwrap();
    assert!(
        !out.status.success(),
        "a client that does not trust the certificate got in"
    );
    let mut args = strings(&protocol);
    args.extend(strings(&["--run-id", &run_id("tls"), "--connect", &router]));
    args.extend(["--zenoh-config".into(), tls_client.display().to_string()]);
    let (launcher, lines) = hosts.launch_two_hosts(&args, Stdio::inherit());
    let got = report(lines);
    let status = hosts.wait(launcher, 120);
    assert!(status.success(), "launcher: {status}");
    assert_eq!(got, want, "over TLS, the same run");
}
