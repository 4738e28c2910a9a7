//! The distributed runtime end to end, with real Zenoh sessions and one process per
//! component: lockstep runs are bit-identical to `lida run`, two launches at once do not hear
//! each other, a component killed with SIGKILL is noticed and the run stopped, and no process
//! of a run outlives it.

mod common;

use common::{assert_no_orphans, free_endpoint, lida, ok, processes_of, root, run_id};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The protocol both placements run in the bit-identity test (JSON report).
fn protocol(seed: &str) -> [&str; 7] {
    ["--seed", seed, "--trials", "2", "--steps", "80", "--json"]
}

fn in_process(seed: &str, trace: &std::path::Path) -> String {
    let out = lida()
        .arg("run")
        .args(protocol(seed))
        .args(["--trace", trace.to_str().unwrap()])
        .output()
        .unwrap();
    ok(out, "lida run")
}

fn launched(seed: &str, run: &str, trace: &std::path::Path) -> std::process::Child {
    lida()
        .arg("launch")
        .args(protocol(seed))
        .args(["--run-id", run, "--trace", trace.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

#[test]
fn lockstep_launch_is_bit_identical_to_run_and_two_runs_do_not_collide() {
    let dir = tempfile::tempdir().unwrap();
    let (ra, rb) = (run_id("a"), run_id("b"));
    // Two launches at once: the second finds the default port taken and listens elsewhere.
    let a = launched("7", &ra, &dir.path().join("a.jsonl"));
    let b = launched("8", &rb, &dir.path().join("b.jsonl"));
    let (out_a, out_b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    // It tells its cycle rate: 2 trials × 81 cycles.
    let stderr = String::from_utf8_lossy(&out_a.stderr);
    assert!(
        stderr.contains("162 cycles in ") && stderr.contains(" cycles/s)"),
        "{stderr}"
    );
    let report_a = ok(out_a, "launch a");
    let report_b = ok(out_b, "launch b");
    let expect_a = in_process("7", &dir.path().join("ra.jsonl"));
    let expect_b = in_process("8", &dir.path().join("rb.jsonl"));
    let json = |s: &str| serde_json::from_str::<serde_json::Value>(s).unwrap();
    assert_eq!(
        json(&report_a),
        json(&expect_a),
        "per-trial metrics and counters, seed 7"
    );
    assert_eq!(json(&report_b), json(&expect_b), "seed 8");
    assert_ne!(json(&report_a), json(&report_b));
    for (launch, run) in [("a.jsonl", "ra.jsonl"), ("b.jsonl", "rb.jsonl")] {
        let l = std::fs::read(dir.path().join(launch)).unwrap();
        let r = std::fs::read(dir.path().join(run)).unwrap();
        assert!(
            !l.is_empty() && l == r,
            "{launch}: the reward-update trace equals lida run's"
        );
    }
    assert_no_orphans(&ra);
    assert_no_orphans(&rb);
}

/// `lida launch` of seed 9 (2 trials × 80 steps) under `placement` (none: the default), as
/// run `run`, its router on any free port (`:0`, which the nodes must be told as the port it
/// got): the finished process's output.
fn launch_seed_9(run: &str, placement: Option<&str>, extra: &[&str]) -> Output {
    let mut cmd = lida();
    cmd.env("RUST_LOG", "error,lida_node=info").args([
        "launch",
        "--seed",
        "9",
        "--trials",
        "2",
        "--steps",
        "80",
        "--json",
        "--run-id",
        run,
        "--listen",
        "tcp/127.0.0.1:0",
    ]);
    if let Some(p) = placement {
        cmd.args(["--placement", p]);
    }
    cmd.args(extra).output().unwrap()
}

#[test]
fn grouped_processes_with_frames_over_zenoh_and_shm_frames_give_the_same_run() {
    let dir = tempfile::tempdir().unwrap();
    let expect = in_process("9", &dir.path().join("r.jsonl"));
    let json = |s: &str| serde_json::from_str::<serde_json::Value>(s).unwrap();
    for (tag, placement, extra) in [
        // Two processes, frames over Zenoh.
        (
            "grouped",
            Some("examples/placements/two_processes.toml"),
            &[][..],
        ),
        // One process per component, frames and messages over iceoryx2.
        ("shm", None, &[]),
        // Nodes that never poll (spin_us = 0): the timing changes, nothing else.
        ("quiet", Some("examples/placements/quiet.toml"), &[]),
        // Every node on CPU 0, polling 20 µs.
        ("one-cpu", None, &["--node-cpus", "0"]),
    ] {
        let run = run_id(tag);
        let out = launch_seed_9(&run, placement, extra);
        let stderr = String::from_utf8_lossy(&out.stderr).to_string();
        assert_eq!(json(&ok(out, tag)), json(&expect), "{tag}");
        if placement.is_none() {
            // 2 trials × 80 steps × 5 substeps (paper_arena.toml): all reached Sensory Memory.
            assert!(
                stderr.contains("800 substep frames over iceoryx2"),
                "{stderr}"
            );
        }
        if !extra.is_empty() {
            assert!(stderr.contains("nodes on CPU 0"), "{stderr}");
        }
        assert_no_orphans(&run);
    }
}

#[test]
fn a_component_killed_mid_run_is_named_and_the_run_stopped() {
    let run = run_id("kill");
    let mut launch = lida()
        .args([
            "launch", "--trials", "1000", "--steps", "500", "--run-id", &run,
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the csm node runs, then SIGKILL it.
    let watchdog = Instant::now() + Duration::from_secs(60);
    let victim = loop {
        assert!(Instant::now() < watchdog, "the csm node never started");
        let found = processes_of(&run).into_iter().find(|pid| {
            let cmd = std::fs::read(format!("/proc/{pid}/cmdline")).unwrap_or_default();
            let args: Vec<&[u8]> = cmd.split(|b| *b == 0).collect();
            args.len() > 2 && args[1] == b"node" && args[2] == b"csm"
        });
        if let Some(pid) = found {
            break pid;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    std::thread::sleep(Duration::from_millis(300));
    assert!(
        Command::new("kill")
            .args(["-KILL", &victim.to_string()])
            .status()
            .unwrap()
            .success()
    );
    // The launcher must notice, stop the others and exit non-zero well before 1000 trials end.
    let out = loop {
        if let Some(_status) = launch.try_wait().unwrap() {
            break launch.wait_with_output().unwrap();
        }
        if Instant::now() > watchdog {
            let _ = launch.kill();
            panic!("the launcher did not notice the killed component");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("`csm` died"),
        "the launcher names the dead component: {err}"
    );
    assert_no_orphans(&run);
}

#[test]
fn bad_placements_and_configs_are_refused_before_anything_starts() {
    let dir = tempfile::tempdir().unwrap();
    let placement = dir.path().join("p.toml");
    std::fs::write(
        &placement,
        "[[process]]\ncomponents = [\"environment\", \"pamm\"]\n",
    )
    .unwrap();
    let out = lida()
        .args(["launch", "--placement", placement.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown component `pamm`"));
    // An external among built-ins: it runs alone, and the error says so.
    let graph = root().join("agent_configs/graphs/python_attention.toml");
    let out = lida()
        .args(["node", "pam,attention", "--run-id", "never-started"])
        .args(["--agent", "agent_configs/dynamic.toml"])
        .args(["--world", "world_configs/paper_arena.toml", "--graph"])
        .arg(&graph)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("`attention` is an external component: it runs alone"),
        "{err}"
    );
    let out = lida()
        .args(["launch", "--agent", "nope.toml"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let out = lida()
        .args(["launch", "--node-cpus", "0,4095"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--node-cpus: CPU 4095 is not one"), "{err}");
}

/// A long run listening on its own endpoint; interrupted (SIGINT, like Ctrl-C) on drop.
pub struct LiveRun {
    pub run: String,
    pub endpoint: String,
    child: std::process::Child,
}

impl LiveRun {
    pub fn start(tag: &str) -> Self {
        let (run, endpoint) = (run_id(tag), free_endpoint());
        let child = lida()
            .args([
                "launch", "--trials", "1000", "--steps", "500", "--run-id", &run, "--listen",
                &endpoint,
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // From here on, a failing assertion still stops the run (Drop).
        let live = Self {
            run,
            endpoint,
            child,
        };
        let deadline = Instant::now() + Duration::from_secs(60);
        loop {
            let out = lida()
                .args([
                    "topic",
                    "echo",
                    &format!("lida/{}/sms/output", live.run),
                    "--count",
                    "1",
                    "--connect",
                    &live.endpoint,
                ])
                .output()
                .unwrap();
            if out.status.success() && !out.stdout.is_empty() {
                break;
            }
            assert!(Instant::now() < deadline, "the run never started");
            std::thread::sleep(Duration::from_millis(100));
        }
        live
    }

    /// Ctrl-C: the launcher stops every child and exits.
    pub fn interrupt(mut self) -> Output {
        assert!(
            Command::new("kill")
                .args(["-INT", &self.child.id().to_string()])
                .status()
                .unwrap()
                .success()
        );
        let deadline = Instant::now() + Duration::from_secs(30);
        while self.child.try_wait().unwrap().is_none() {
            assert!(Instant::now() < deadline, "the launcher ignored Ctrl-C");
            std::thread::sleep(Duration::from_millis(20));
        }
        let child = std::mem::replace(&mut self.child, Command::new("true").spawn().unwrap());
        child.wait_with_output().unwrap()
    }
}

impl Drop for LiveRun {
    fn drop(&mut self) {
        let _ = Command::new("kill")
            .args(["-INT", &self.child.id().to_string()])
            .status();
        let _ = self.child.wait();
    }
}

#[test]
fn topic_and_graph_see_a_live_run_and_ctrl_c_stops_it_cleanly() {
    let live = LiveRun::start("topic");
    let connect = ["--connect", live.endpoint.as_str()];
    let list = ok(
        lida()
            .args(["topic", "list"])
            .args(connect)
            .output()
            .unwrap(),
        "topic list",
    );
    for key in [
        "environment/frame",
        "sensory_memory/data",
        "global_workspace/broadcast",
        "sms/output",
    ] {
        assert!(
            list.contains(&format!("lida/{}/{key}", live.run)),
            "{key} in\n{list}"
        );
    }
    let echo = ok(
        lida()
            .args([
                "topic",
                "echo",
                &format!("lida/{}/pam/percept", live.run),
                "--count",
                "3",
            ])
            .args(connect)
            .output()
            .unwrap(),
        "topic echo",
    );
    let lines: Vec<&str> = echo.lines().collect();
    assert_eq!(lines.len(), 3, "{echo}");
    for line in lines {
        let (_, json) = line.split_once(' ').unwrap();
        let v: serde_json::Value = serde_json::from_str(json).unwrap();
        assert!(
            v["body"]["nodes"].is_u64() && v["stamp"]["step"].is_u64(),
            "{line}"
        );
    }
    let hz = ok(
        lida()
            .args([
                "topic",
                "hz",
                &format!("lida/{}/environment/frame", live.run),
                "--seconds",
                "2",
            ])
            .args(connect)
            .output()
            .unwrap(),
        "topic hz",
    );
    let rate: f64 = hz
        .lines()
        .next()
        .unwrap()
        .rsplit(": ")
        .next()
        .unwrap()
        .trim_end_matches(" Hz")
        .parse()
        .unwrap();
    assert!(rate > 0.0, "{hz}");
    let graph = ok(
        lida().args(["graph"]).args(connect).output().unwrap(),
        "graph",
    );
    assert!(graph.contains("digraph lida"), "{graph}");
    // One process per component on one host: every edge is shared memory.
    assert!(
        graph.contains(&format!(
            "\"{0}/global_workspace\" -> \"{0}/sms\" [label=\"broadcast\", style=bold]",
            live.run
        )),
        "{graph}"
    );
    assert!(
        graph.contains("← environment/frame (shared memory)"),
        "{graph}"
    );
    assert!(!graph.contains("(zenoh)"), "{graph}");
    assert_eq!(graph.matches(" alive pid ").count(), 9, "{graph}");
    let run = live.run.clone();
    let out = live.interrupt();
    assert!(!out.status.success(), "an interrupted run is not a success");
    assert!(String::from_utf8_lossy(&out.stderr).contains("interrupted"));
    assert_no_orphans(&run);
}

#[test]
fn a_python_zenoh_client_decodes_every_message_kind_of_a_live_run() {
    // Short trials so that trial ends come by quickly.
    let (run, endpoint) = (run_id("py"), free_endpoint());
    let mut child = lida()
        .args([
            "launch", "--trials", "1000", "--steps", "20", "--run-id", &run, "--listen", &endpoint,
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let script = root().join("tests/python/subscribe_all.py");
    let out = Command::new("python3")
        .arg(&script)
        .args([&endpoint, &run, "20"])
        .output()
        .unwrap();
    let _ = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status();
    let _ = child.wait();
    let summary = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "python: {summary} {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_str(summary.trim()).unwrap();
    for (port, count) in v["counts"].as_object().unwrap() {
        assert!(count.as_u64().unwrap() >= 1, "{port}: {summary}");
    }
    assert_no_orphans(&run);
}

#[test]
fn free_run_reports_the_steps_each_module_missed() {
    let run = run_id("free");
    // 1000× real time: a step every 50 µs of wall time, faster than any cycle over 9 hops.
    let out = lida()
        .args([
            "launch",
            "--trials",
            "1",
            "--steps",
            "400",
            "--free-run",
            "1000",
            "--run-id",
            &run,
        ])
        .output()
        .unwrap();
    let printed = ok(out, "free-run launch");
    let row = |component: &str| -> (u64, u64) {
        let line = printed
            .lines()
            .find(|l| l.trim_start().starts_with(component))
            .unwrap_or_else(|| panic!("{component} in\n{printed}"));
        let n: Vec<u64> = line
            .split_whitespace()
            .filter_map(|w| w.parse().ok())
            .collect();
        (n[0], n[1])
    };
    let (processed, missed) = row("environment");
    assert_eq!(
        processed + missed,
        400,
        "every step is either commanded or missed\n{printed}"
    );
    assert!(
        missed > 0,
        "the agent cannot keep up with 1000× real time\n{printed}"
    );
    for component in [
        "sensory_memory",
        "pam",
        "csm",
        "attention",
        "global_workspace",
        "procedural_memory",
        "action_selection",
        "sms",
    ] {
        let (processed, _missed) = row(component);
        assert!(processed > 0, "{component}\n{printed}");
    }
    assert_no_orphans(&run);
}

#[test]
fn garbage_on_the_bus_is_reported_and_dropped_and_changes_nothing() {
    use zenoh::Wait;
    let dir = tempfile::tempdir().unwrap();
    let _ = dir;
    let expect = ok(
        lida()
            .args([
                "run", "--seed", "4", "--trials", "2", "--steps", "600", "--json",
            ])
            .output()
            .unwrap(),
        "lida run",
    );
    let (run, endpoint) = (run_id("garbage"), free_endpoint());
    let launch = lida()
        .args([
            "launch", "--seed", "4", "--trials", "2", "--steps", "600", "--json", "--run-id", &run,
            "--listen", &endpoint,
        ])
        // Messages between processes over Zenoh: the consumers hear the injected garbage (over
        // shared memory they would not even see it).
        .args(["--placement", "examples/placements/zenoh_messages.toml"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Tried again until the launcher's router is up.
    let session = common::zenoh_session(&endpoint);
    let pid = launch.id();
    let injector = std::thread::spawn(move || {
        let mut sent = 0;
        while std::fs::metadata(format!("/proc/{pid}")).is_ok() && sent < 2000 {
            for port in ["pam/percept", "sms/output", "global_workspace/broadcast"] {
                session
                    .put(format!("lida/{run}/{port}"), "{not json")
                    .wait()
                    .unwrap();
            }
            sent += 1;
            std::thread::sleep(Duration::from_millis(1));
        }
        sent
    });
    let out = launch.wait_with_output().unwrap();
    let sent = injector.join().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(sent > 0);
    let json = |s: &str| serde_json::from_str::<serde_json::Value>(s).unwrap();
    let mut got = json(&ok(out, "launch with garbage"));
    // The report counts what it dropped (and has the field only then).
    let dropped = got.as_object_mut().unwrap().remove("dropped_messages");
    assert!(dropped.and_then(|d| d.as_u64()).is_some_and(|d| d > 0));
    assert_eq!(got, json(&expect), "garbage changed the run");
    assert!(
        stderr.contains("dropped a message") && stderr.contains("/pam/percept"),
        "the error names the key: {stderr}"
    );
}

/// `lida run` and `lida launch` of the graph `graph` (seed 7, 2 trials × 250 steps), run from
/// `dir`: their JSON reports, and whether their traces are byte-identical (and not empty).
fn run_and_launch_graph(dir: &std::path::Path, graph: &str, tag: &str) -> (String, String) {
    let args = ["--seed", "7", "--trials", "2", "--steps", "250", "--json"];
    let (run_trace, launch_trace) = (dir.join("run.jsonl"), dir.join("launch.jsonl"));
    let in_process = lida()
        .current_dir(dir)
        .args(["run", "--graph", graph])
        .args(args)
        .args(["--trace", run_trace.to_str().unwrap()])
        .output()
        .unwrap();
    let in_process = ok(in_process, "lida run --graph");
    let run = run_id(tag);
    let launched = lida()
        .current_dir(dir)
        .args(["launch", "--graph", graph, "--run-id", &run])
        .args(args)
        .args(["--trace", launch_trace.to_str().unwrap()])
        .output()
        .unwrap();
    let launched = ok(launched, "lida launch --graph");
    assert_no_orphans(&run);
    let (r, l) = (
        std::fs::read(&run_trace).unwrap(),
        std::fs::read(&launch_trace).unwrap(),
    );
    assert!(
        !r.is_empty() && r == l,
        "{graph}: the launched trace equals lida run's"
    );
    (in_process, launched)
}

/// Each codelet's wins in a JSON report.
fn codelet_wins(report: &str) -> serde_json::Value {
    let report: serde_json::Value = serde_json::from_str(report).unwrap();
    report["codelet_wins"].clone()
}

#[test]
fn two_codelets_compete_the_same_in_process_and_launched_and_both_win() {
    let dir = tempfile::tempdir().unwrap();
    let graph = root().join("agent_configs/graphs/two_codelets.toml");
    let (in_process, launched) =
        run_and_launch_graph(dir.path(), graph.to_str().unwrap(), "codelets");
    assert_eq!(in_process, launched, "the reports are the same");
    let wins = codelet_wins(&in_process);
    for codelet in ["attention", "stuck_attention"] {
        assert!(
            wins[codelet].as_u64().unwrap() > 0,
            "{codelet} never won: {wins}"
        );
    }
    // The trace names the codelet whose broadcast cued each update, both of them.
    let trace = std::fs::read_to_string(dir.path().join("run.jsonl")).unwrap();
    assert!(
        trace.contains(r#""codelet":"stuck_attention""#),
        "no update cued by the stuck codelet"
    );
    assert!(trace.contains(r#""codelet":"attention""#));
}

#[test]
fn a_graph_outside_the_checkout_extends_the_shipped_cycle_with_a_second_codelet() {
    // The extending file is written in a temporary folder, and the commands run from there,
    // so only the shipped name can find the base.
    let dir = tempfile::tempdir().unwrap();
    let graph = r#"extends = "lida_cycle"

[[component]]
name = "stuck_attention"
kind = "attention"
inputs = { situation = "csm/situation" }
params = { requires = ["wedged"], content = "attended", base_activation = 1.9 }

[[component]]
name = "global_workspace"
inputs = { coalition = ["attention/coalition", "stuck_attention/coalition"] }
"#;
    std::fs::write(dir.path().join("mine.toml"), graph).unwrap();
    let (in_process, launched) = run_and_launch_graph(dir.path(), "mine.toml", "extends");
    assert_eq!(in_process, launched, "the reports are the same");
    let wins = codelet_wins(&in_process);
    assert!(wins["stuck_attention"].as_u64().unwrap() > 0, "{wins}");
}
