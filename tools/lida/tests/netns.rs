//! Across machines: two hosts as network namespaces joined by a veth pair, `zenohd` on the
//! first, the environment on the first and every agent module on the second. The run equals
//! `lida run` with the same seed. Needs root and iproute2 (CI runs as root) and `zenohd` on the
//! PATH (`.ci/run` installs it). The namespaces, the veth pair and every process are removed at
//! the end, also when the test fails.

mod common;

use common::root;
use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn ip(args: &[&str]) {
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

/// Two namespaces `<tag>a` and `<tag>b` with 10.199.<n>.1 and .2 on a veth pair.
struct Hosts {
    a: String,
    b: String,
    addr_a: String,
    children: Vec<Child>,
}

impl Hosts {
    fn new() -> Self {
        let n = std::process::id() % 250 + 1;
        let tag = format!("lida{}", std::process::id() % 100_000);
        let (a, b) = (format!("{tag}a"), format!("{tag}b"));
        let (va, vb) = (format!("{tag}va"), format!("{tag}vb"));
        let hosts = Self {
            a: a.clone(),
            b: b.clone(),
            addr_a: format!("10.199.{n}.1"),
            children: Vec::new(),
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
        let child = Command::new("ip")
            .args(["netns", "exec", ns, program])
            .args(args)
            .current_dir(root())
            .env("RUST_LOG", "error")
            .stdout(stdout)
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap();
        self.children.push(child);
        self.children.last_mut().unwrap()
    }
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
    let lida = env!("CARGO_BIN_EXE_lida");
    let expected = Command::new(lida)
        .args([
            "run", "--seed", "5", "--trials", "2", "--steps", "60", "--json",
        ])
        .current_dir(root())
        .output()
        .unwrap();
    assert!(expected.status.success());
    let mut hosts = Hosts::new();
    let router = format!("tcp/{}:7447", hosts.addr_a);
    let zenohd = [
        "-l".to_string(),
        router.clone(),
        "--no-multicast-scouting".into(),
    ];
    hosts.spawn(&hosts.a.clone(), "zenohd", &zenohd, Stdio::null());
    std::thread::sleep(Duration::from_millis(500));
    let dir = tempfile::tempdir().unwrap();
    let placement = dir.path().join("two_hosts.toml");
    std::fs::write(
        &placement,
        "[[process]]\ncomponents = [\"environment\"]\n\n[[process]]\ncomponents = [\"sensory_memory\", \"pam\", \"csm\", \"attention\", \"global_workspace\", \"procedural_memory\", \"action_selection\", \"sms\"]\nhost = \"agent-host\"\n",
    )
    .unwrap();
    let launch_args: Vec<String> = [
        "launch",
        "--seed",
        "5",
        "--trials",
        "2",
        "--steps",
        "60",
        "--json",
        "--connect",
        &router,
        "--placement",
        placement.to_str().unwrap(),
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let a = hosts.a.clone();
    let launcher = hosts.spawn(&a, lida, &launch_args, Stdio::piped());
    let mut lines = BufReader::new(launcher.stdout.take().unwrap()).lines();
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
    let b = hosts.b.clone();
    hosts.spawn(&b, &program, &args, Stdio::null());
    let report: String = lines.map(|l| l.unwrap()).collect::<Vec<_>>().join("\n");
    let deadline = Instant::now() + Duration::from_secs(60);
    let launcher = &mut hosts.children[1];
    loop {
        if let Some(status) = launcher.try_wait().unwrap() {
            assert!(status.success(), "launcher: {status}\n{report}");
            break;
        }
        assert!(Instant::now() < deadline, "the two-host run did not finish");
        std::thread::sleep(Duration::from_millis(20));
    }
    let got: serde_json::Value = serde_json::from_str(&report).unwrap();
    let want: serde_json::Value = serde_json::from_slice(&expected.stdout).unwrap();
    assert_eq!(
        got, want,
        "two hosts through zenohd give the same run as one process"
    );
}
