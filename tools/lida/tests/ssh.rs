//! Many machines from one command: `lida launch` on host A starts every agent module on host B
//! itself, over ssh (`[hosts.agent-host] ssh = ...` in the placement), through a `zenohd` with
//! logins on a third namespace (`common::sshnet`). The run equals `lida run`'s byte for byte;
//! with `--restart` a SIGKILLed SMS on B is started again over ssh with the same result; a
//! killed ssh session fails the launch naming the host; a `lida` of another build on B is
//! refused before anything starts, and what a remote node says comes back prefixed
//! `host/components`. An external component (the Python attention codelet) placed on B runs
//! there from the files shipped to it, with the built-in's trace; when its session closes, its
//! `lida node` stops it and removes its folder. No process's command line (nor an external's
//! environment) ever holds the Zenoh password, and no process of the run is left afterwards.
//! Needs root, iproute2, `zenohd`, openssh-server and openssh-client (`.ci/run` installs them).

mod common;

use common::argv::ArgvWatch;
use common::sshnet::SshNet;
use common::{assert_no_orphans, root, run_id};
use std::io::Read;
use std::path::Path;
use std::process::{Child, Command, ExitStatus};
use std::time::{Duration, Instant};

/// The agent modules' process on B, as the launcher starts it.
const AGENT: &str =
    "sensory_memory,pam,csm,attention,global_workspace,procedural_memory,action_selection,sms";

/// `lida run --json` with `protocol` and `--trace trace`: the report every placement must give.
fn reference(protocol: &[&str], trace: &Path) -> serde_json::Value {
    let out = Command::new(env!("CARGO_BIN_EXE_lida"))
        .args(["run", "--json", "--trace"])
        .arg(trace)
        .args(protocol)
        .current_dir(root())
        .output()
        .unwrap();
    assert!(out.status.success());
    serde_json::from_slice(&out.stdout).unwrap()
}

fn strings(words: &[&str]) -> Vec<String> {
    words.iter().map(|w| w.to_string()).collect()
}

/// Waits up to `seconds` for `child` to exit (else kills it and fails); its status, standard
/// output and error.
fn finish(child: &mut Child, seconds: u64) -> (ExitStatus, String, String) {
    let read = |mut from: Box<dyn Read + Send>| {
        std::thread::spawn(move || {
            let mut text = String::new();
            let _ = from.read_to_string(&mut text);
            text
        })
    };
    let out = read(Box::new(child.stdout.take().unwrap()));
    let err = read(Box::new(child.stderr.take().unwrap()));
    let deadline = Instant::now() + Duration::from_secs(seconds);
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            panic!(
                "the launch did not end in {seconds} s: {}",
                err.join().unwrap()
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    (status, out.join().unwrap(), err.join().unwrap())
}

/// Waits until the trace at `path` has `lines` lines.
fn wait_for_trace(path: &Path, lines: usize) {
    let deadline = Instant::now() + Duration::from_secs(60);
    while std::fs::read_to_string(path).map_or(0, |t| t.lines().count()) < lines {
        assert!(Instant::now() < deadline, "the run did not get that far");
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// The pid of the node process on B (its command line names the run and `--run-stdin`).
fn remote_node(run: &str) -> u32 {
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        let found = common::processes_of(run).into_iter().find(|pid| {
            std::fs::read(format!("/proc/{pid}/cmdline"))
                .is_ok_and(|c| String::from_utf8_lossy(&c).contains("--run-stdin"))
        });
        if let Some(pid) = found {
            return pid;
        }
        assert!(Instant::now() < deadline, "no node of {run} on host b");
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn kill(pid: u32) {
    let status = Command::new("kill")
        .args(["-9", &pid.to_string()])
        .status()
        .unwrap();
    assert!(status.success());
}

#[test]
fn one_launch_puts_the_agent_on_host_b_over_ssh_and_gives_lida_runs_trace() {
    let protocol = ["--seed", "5", "--trials", "2", "--steps", "60"];
    let mut net = SshNet::new();
    let want = reference(&protocol, &net.file("want.jsonl"));
    let run = run_id("ssh");
    let placement = net.placement(Path::new(env!("CARGO_BIN_EXE_lida")));
    let trace = net.file("got.jsonl");
    let mut args = strings(&protocol);
    args.extend(strings(&["--json", "--run-id", &run, "--placement"]));
    args.push(placement.display().to_string());
    args.extend(["--trace".into(), trace.display().to_string()]);
    let password = net.logins.lida_password.clone();
    assert!(
        std::fs::read_to_string(&net.logins.lida)
            .unwrap()
            .contains(&password)
    );
    let watch = ArgvWatch::start(password, &run);
    let launcher = net.launch(&args);
    let (status, stdout, stderr) = finish(launcher, 120);
    let (leaked, remote_seen) = watch.finish();
    assert!(status.success(), "launcher: {status}: {stderr}");
    let got: serde_json::Value =
        serde_json::from_str(&stdout).unwrap_or_else(|e| panic!("{e}: {stdout}"));
    assert_eq!(got, want, "the agent on host b over ssh gives the same run");
    assert_eq!(
        std::fs::read(&trace).unwrap(),
        std::fs::read(net.file("want.jsonl")).unwrap(),
        "the trace of a run started over ssh"
    );
    assert!(
        !stdout.contains("on host"),
        "nothing to start by hand: {stdout}"
    );
    assert!(remote_seen > 0, "the watch never saw the node on host b");
    assert_eq!(
        leaked,
        Vec::<String>::new(),
        "the password on a command line"
    );
    // One shared connection: sshd accepted one login for the version check and the node.
    let log = std::fs::read_to_string(net.file("sshd.log")).unwrap();
    assert_eq!(log.matches("Accepted publickey").count(), 1, "{log}");
    assert_no_orphans(&run);
}

#[test]
fn a_sigkilled_sms_on_host_b_is_started_again_over_ssh_with_the_same_result() {
    let protocol = ["--seed", "5", "--trials", "3", "--steps", "400"];
    let mut net = SshNet::new();
    let want = reference(&protocol, &net.file("want.jsonl"));
    let run = run_id("sshre");
    let placement = net.placement(Path::new(env!("CARGO_BIN_EXE_lida")));
    let trace = net.file("got.jsonl");
    let mut args = strings(&protocol);
    args.extend(strings(&[
        "--json",
        "--run-id",
        &run,
        "--restart",
        "--placement",
    ]));
    args.push(placement.display().to_string());
    args.extend(["--trace".into(), trace.display().to_string()]);
    args.extend([
        "--state-dir".into(),
        net.file("state").display().to_string(),
    ]);
    net.launch(&args);
    let index = net.children.len() - 1;
    wait_for_trace(&trace, 150);
    kill(remote_node(&run));
    let (status, stdout, stderr) = finish(&mut net.children[index], 180);
    assert!(status.success(), "launcher: {status}: {stderr}");
    assert!(
        stderr.contains("rewinding to the start of trial"),
        "{stderr}"
    );
    assert!(
        !stderr.contains("waiting up to"),
        "nobody starts anything by hand: {stderr}"
    );
    let got: serde_json::Value =
        serde_json::from_str(&stdout).unwrap_or_else(|e| panic!("{e}: {stdout}"));
    assert_eq!(got, want, "the restarted run's report");
    assert_eq!(
        std::fs::read(&trace).unwrap(),
        std::fs::read(net.file("want.jsonl")).unwrap(),
        "the restarted run's trace"
    );
    assert_no_orphans(&run);
}

/// Launches `args` on `net`, and once its trace has 10 lines kills every ssh session on host
/// B; the launch's exit status and standard error, within 20 s (the peer timeout: the
/// launcher hears of it from ssh, not from a lease).
fn cut_sessions_mid_run(net: &mut SshNet, args: &[String], trace: &Path) -> (ExitStatus, String) {
    net.launch(args);
    let index = net.children.len() - 1;
    wait_for_trace(trace, 10);
    let sessions = net.sshd_sessions();
    assert!(!sessions.is_empty(), "no ssh session on host b");
    for pid in sessions {
        kill(pid);
    }
    let (status, _, stderr) = finish(&mut net.children[index], 20);
    (status, stderr)
}

#[test]
fn a_killed_ssh_session_fails_the_launch_naming_the_host() {
    let protocol = ["--seed", "5", "--trials", "2", "--steps", "5000"];
    let mut net = SshNet::new();
    let run = run_id("sshcut");
    let placement = net.placement(Path::new(env!("CARGO_BIN_EXE_lida")));
    let trace = net.file("got.jsonl");
    let mut args = strings(&protocol);
    args.extend(strings(&[
        "--run-id",
        &run,
        "--peer-timeout",
        "20",
        "--placement",
    ]));
    args.push(placement.display().to_string());
    args.extend(["--trace".into(), trace.display().to_string()]);
    let (status, stderr) = cut_sessions_mid_run(&mut net, &args, &trace);
    assert!(!status.success(), "the run went on without its agent");
    assert!(stderr.contains("agent-host"), "the host is named: {stderr}");
    assert_no_orphans(&run);
}

/// A `lida` in `dir` whose `--version` says `version` and which, asked for anything else,
/// says so on its standard error and exits 3.
fn fake(dir: &Path, name: &str, version: &str) -> std::path::PathBuf {
    use std::os::unix::fs::PermissionsExt;
    let path = dir.join(name);
    let script = format!(
        "#!/bin/sh\nif [ \"$1\" = --version ]; then echo '{version}'; exit 0; fi\n\
         echo \"not lida: $1 $2\" >&2\nexit 3\n"
    );
    std::fs::write(&path, script).unwrap();
    std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755)).unwrap();
    path
}

#[test]
fn a_lida_of_another_build_on_host_b_is_refused_and_a_remote_nodes_words_come_back() {
    let mut net = SshNet::new();
    let mine = Command::new(env!("CARGO_BIN_EXE_lida"))
        .arg("--version")
        .output()
        .unwrap();
    let mine = String::from_utf8(mine.stdout).unwrap().trim().to_owned();
    assert!(mine.starts_with("lida ") && mine.contains('('), "{mine}");
    let other = "lida 0.0.1 (0123456789ab)";
    let run = run_id("sshold");
    let placement = net.placement(&fake(net.dir.path(), "old-lida", other));
    let args = [
        strings(&["--run-id", &run, "--placement"]),
        vec![placement.display().to_string()],
    ]
    .concat();
    let (status, _, stderr) = finish(net.launch(&args), 60);
    assert!(!status.success(), "a lida of another build was used");
    assert!(
        stderr.contains(other) && stderr.contains(&mine),
        "both builds named: {stderr}"
    );
    assert!(stderr.contains("agent-host"), "{stderr}");
    assert_no_orphans(&run);
    // The same version, but not lida: what it says comes back, prefixed with host and components.
    let run = run_id("sshfake");
    let placement = net.placement(&fake(net.dir.path(), "fake-lida", &mine));
    let args = [
        strings(&["--run-id", &run, "--placement"]),
        vec![placement.display().to_string()],
    ]
    .concat();
    let (status, _, stderr) = finish(net.launch(&args), 60);
    assert!(!status.success(), "a node that exited made no failure");
    let said = format!("agent-host/{AGENT}: not lida: node {AGENT}");
    assert!(stderr.contains(&said), "{said}: {stderr}");
    assert!(
        stderr.contains("ssh session to host `agent-host` ended"),
        "{stderr}"
    );
    assert_no_orphans(&run);
}

/// A placement of `python_attention.toml` with every built-in component on A and the Python
/// attention codelet on B, whose `env` names this machine's Python (with eclipse-zenoh) and
/// this checkout's `lida_component`.
fn external_placement(net: &SshNet) -> std::path::PathBuf {
    let python = Command::new("python3")
        .args(["-c", "import sys, zenoh; print(sys.executable)"])
        .output()
        .unwrap();
    assert!(python.status.success(), "python3 with eclipse-zenoh");
    let python = String::from_utf8(python.stdout).unwrap();
    let bin = Path::new(python.trim())
        .parent()
        .unwrap()
        .display()
        .to_string();
    let text = format!(
        "[[process]]\ncomponents = [\"environment\", \"sensory_memory\", \"pam\", \"csm\", \
         \"global_workspace\", \"procedural_memory\", \"action_selection\", \"sms\"]\n\n\
         [[process]]\ncomponents = [\"attention\"]\nhost = \"agent-host\"\n\n\
         [hosts.agent-host]\nssh = \"{}\"\nlida = {:?}\nworkdir = {:?}\n\
         env = {{ PATH = {:?}, PYTHONPATH = {:?} }}\n",
        common::sshnet::B_ALIAS,
        env!("CARGO_BIN_EXE_lida"),
        net.dir.path().display().to_string(),
        format!("{bin}:/usr/bin:/bin"),
        root().join("tools/python").display().to_string(),
    );
    let path = net.file("external_on_b.toml");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn an_external_component_on_host_b_runs_from_its_shipped_files_and_gives_lida_runs_trace() {
    let protocol = ["--seed", "5", "--trials", "2", "--steps", "60"];
    let mut net = SshNet::new();
    // The built-in attention codelet, in one process.
    let want = reference(&protocol, &net.file("want.jsonl"));
    let run = run_id("sshext");
    let graph = root().join("agent_configs/graphs/python_attention.toml");
    let trace = net.file("got.jsonl");
    let mut args = strings(&protocol);
    args.extend(strings(&["--json", "--run-id", &run, "--graph"]));
    args.push(graph.display().to_string());
    args.push("--placement".into());
    args.push(external_placement(&net).display().to_string());
    args.extend(["--trace".into(), trace.display().to_string()]);
    // What the component's folder must hold on B: its graph, its command's script, its ports'
    // schema files.
    let files = [
        "python_attention.toml",
        "../../tools/components/attention.py",
        "../../tools/components/schemas/situation.json",
        "../../tools/components/schemas/coalition.json",
    ];
    let password = net.logins.lida_password.clone();
    let watch = ArgvWatch::with_files(password, &run, &files);
    let (status, stdout, stderr) = finish(net.launch(&args), 120);
    let (leaked, remote_seen, externals) = watch.finish_all();
    assert!(status.success(), "launcher: {status}: {stderr}");
    let got: serde_json::Value =
        serde_json::from_str(&stdout).unwrap_or_else(|e| panic!("{e}: {stdout}"));
    assert_eq!(
        got, want,
        "the Python codelet on host b gives the built-in's run"
    );
    assert_eq!(
        std::fs::read(&trace).unwrap(),
        std::fs::read(net.file("want.jsonl")).unwrap(),
        "the trace with the Python codelet on host b"
    );
    assert!(remote_seen > 0, "the watch never saw the process on host b");
    assert_eq!(
        leaked,
        Vec::<String>::new(),
        "the password on a command line"
    );
    let python: Vec<_> = externals
        .values()
        .filter(|s| s.cmdline.contains("attention.py"))
        .collect();
    assert!(!python.is_empty(), "no attention.py seen: {externals:?}");
    for seen in &python {
        assert!(
            !seen.cwd.starts_with(root().canonicalize().unwrap()),
            "it ran in the checkout, not from shipped files: {seen:?}"
        );
        assert!(seen.files.values().all(|&f| f), "shipped: {seen:?}");
        assert_eq!(
            seen.zenoh_config_mode,
            Some(0o600),
            "its credentials in a file of its own: {seen:?}"
        );
        assert!(!seen.cwd.exists(), "its folder outlived it: {seen:?}");
    }
    assert_no_orphans(&run);
    let deadline = Instant::now() + Duration::from_secs(5);
    while externals
        .keys()
        .any(|pid| Path::new(&format!("/proc/{pid}")).exists())
    {
        assert!(
            Instant::now() < deadline,
            "a process of the component outlived the run"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn a_killed_ssh_session_stops_the_external_on_host_b_and_leaves_nothing_there() {
    let protocol = ["--seed", "5", "--trials", "2", "--steps", "5000"];
    let mut net = SshNet::new();
    let run = run_id("sshextcut");
    let graph = root().join("agent_configs/graphs/python_attention.toml");
    let trace = net.file("got.jsonl");
    let mut args = strings(&protocol);
    args.extend(strings(&[
        "--run-id",
        &run,
        "--peer-timeout",
        "20",
        "--graph",
    ]));
    args.push(graph.display().to_string());
    args.push("--placement".into());
    args.push(external_placement(&net).display().to_string());
    args.extend(["--trace".into(), trace.display().to_string()]);
    let watch = ArgvWatch::start(net.logins.lida_password.clone(), &run);
    let (status, stderr) = cut_sessions_mid_run(&mut net, &args, &trace);
    let (leaked, _, externals) = watch.finish_all();
    assert!(!status.success(), "the run went on without its codelet");
    assert!(stderr.contains("agent-host"), "the host is named: {stderr}");
    assert_eq!(
        leaked,
        Vec::<String>::new(),
        "the password on a command line"
    );
    assert!(
        externals
            .values()
            .any(|s| s.cmdline.contains("attention.py")),
        "no attention.py seen: {externals:?}"
    );
    // Its `lida node` stops its processes, then removes its folder.
    let deadline = Instant::now() + Duration::from_secs(5);
    let left = || {
        let alive = externals
            .keys()
            .any(|pid| Path::new(&format!("/proc/{pid}")).exists());
        alive || externals.values().any(|s| s.cwd.exists())
    };
    while left() {
        assert!(
            Instant::now() < deadline,
            "the component outlived its session: {externals:?}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    assert_no_orphans(&run);
}

#[test]
fn an_externals_node_stops_its_command_and_removes_its_folder_when_its_session_closes() {
    use lida_node::shipped::ShippedRun;
    use lida_node::shipped_external::ShippedExternal;
    use zenoh::Wait;
    // No launcher (whose token's end would stop the codelet too): only its standard input.
    let endpoint = common::free_endpoint();
    let mut router = common::zenohd(&endpoint);
    let run = run_id("sshextstdin");
    let graph = root().join("agent_configs/graphs/python_attention.toml");
    let mut shipped = ShippedRun::read(
        &root().join("agent_configs/dynamic.toml"),
        &root().join("world_configs/paper_arena.toml"),
        Some(graph.as_path()),
        None,
    )
    .unwrap();
    let loaded = lida_config::load_graph(&graph).unwrap().config;
    let (_, external) = loaded.externals().next().unwrap();
    let python = root().join("tools/python").display().to_string();
    let env = [("PYTHONPATH".to_owned(), python)].into();
    shipped.external = Some(ShippedExternal::of("attention", external, env).unwrap());
    let mut node = Command::new(env!("CARGO_BIN_EXE_lida"))
        .args([
            "node",
            "attention",
            "--run-id",
            &run,
            "--connect",
            &endpoint,
        ])
        .arg("--run-stdin")
        .env("RUST_LOG", "error")
        .stdin(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = node.stdin.take().unwrap();
    std::io::Write::write_all(&mut stdin, shipped.to_line().as_bytes()).unwrap();
    // Up and serving: its liveliness token.
    let session = common::zenoh_session(&endpoint);
    let token = format!("lida/{run}/alive/attention");
    let deadline = Instant::now() + Duration::from_secs(30);
    while session
        .liveliness()
        .get(&token)
        .wait()
        .unwrap()
        .recv()
        .is_err()
    {
        assert!(Instant::now() < deadline, "the codelet never came up");
        std::thread::sleep(Duration::from_millis(50));
    }
    let seen = common::argv::externals_of(&run, &["python_attention.toml"]);
    assert!(
        seen.values()
            .any(|s| s.cmdline.contains("attention.py") && s.files.values().all(|&f| f)),
        "attention.py in its shipped folder: {seen:?}"
    );
    drop(stdin);
    let deadline = Instant::now() + Duration::from_secs(10);
    let status = loop {
        if let Some(status) = node.try_wait().unwrap() {
            break status;
        }
        assert!(
            Instant::now() < deadline,
            "`lida node` outlived its standard input"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    assert_eq!(
        status.code(),
        Some(4),
        "the ssh session's end, as for a node"
    );
    assert!(
        common::argv::externals_of(&run, &[]).is_empty(),
        "a process of the codelet outlived its node"
    );
    assert!(
        seen.values().all(|s| !s.cwd.exists()),
        "its folder outlived it: {seen:?}"
    );
    drop(session);
    let _ = router.kill();
    let _ = router.wait();
}
