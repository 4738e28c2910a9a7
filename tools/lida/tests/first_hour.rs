//! A first hour without a wall (issue 20), with real processes: each test is named after what
//! a newcomer hit at revision a58068f.
//! - A malformed message hung a lockstep run until a 90 s timeout that blamed the component:
//!   `a_malformed_external_fails_the_lockstep_launch_at_once_naming_sender_port_field_and_receiver`.
//! - A run that waits for a message that never comes said nothing:
//!   `a_stalled_lockstep_launch_names_the_port_and_stamp_it_waits_for`.
//! - A SIGKILLed viewer and a stranger's token stopped the run: each, mid-run,
//!   `a_killed_viewer_leaves_the_lockstep_trace_unchanged`,
//!   `a_strangers_token_leaves_the_lockstep_trace_unchanged`,
//!   `a_killed_viewer_leaves_a_free_run_to_finish`, `a_strangers_token_leaves_a_free_run_to_finish`.
//! - `--ready-timeout 5` waited 30 s: `a_mute_external_is_named_after_the_ready_timeout`.
//! - A bare file name for a graph started its externals in an empty folder:
//!   `a_bare_file_name_graph_runs_its_externals_in_its_folder`, and spawn errors said neither
//!   folder nor command: `a_spawn_error_names_the_folder_and_the_command`.
//! - `extends` outside the checkout failed with `cannot read`:
//!   `extends_from_an_empty_folder_finds_the_shipped_bases_and_names_every_path_tried`.
//! - The rest of the issue's list is named on each test below (`replay` starting a router,
//!   the git revision, free-run `--verify`, closed pipes, exit codes, events, trial numbers,
//!   externals in `topic list` and `graph`).
//!
//! Against another build, e.g. the baseline: `LIDA_TEST_BIN=/tmp/baseline/lida-a58068f`, and
//! for the tests of graphs with externals `LIDA_TEST_CHECKOUT=<a worktree at a58068f>` (an
//! older binary reads only its own graph format and talks to its own Python components).

mod common;

use common::{assert_no_orphans, free_endpoint, lida, ok, processes_of, root, run_id, shipped};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The Python-attention graph with its external replaced by `command`, written into `dir` as
/// `name`, with the schemas beside it.
fn graph_with(dir: &Path, name: &str, command: &str) -> PathBuf {
    let schemas = shipped().join("tools/components/schemas");
    let text =
        std::fs::read_to_string(shipped().join("agent_configs/graphs/python_attention.toml"))
            .unwrap()
            .replace(
                r#"command = ["python3", "../../tools/components/attention.py"]"#,
                &format!("command = {command}"),
            )
            .replace(
                "../../tools/components/schemas",
                &schemas.display().to_string(),
            );
    let graph = dir.join(name);
    std::fs::write(&graph, text).unwrap();
    graph
}

/// `lida launch` of `graph` with the misbehaving attention in `mode`, and `args`.
fn misbehaving_launch(mode: &str, run: &str, args: &[&str]) -> (Output, Duration) {
    let dir = tempfile::tempdir().unwrap();
    let fixture = root().join("tools/lida/tests/fixtures/misbehaving.py");
    let command = format!(r#"["python3", "{}"]"#, fixture.display());
    let graph = graph_with(dir.path(), "misbehaving.toml", &command);
    let started = Instant::now();
    let out = lida()
        .args([
            "launch",
            "--graph",
            graph.to_str().unwrap(),
            "--run-id",
            run,
        ])
        .args([
            "--listen",
            &free_endpoint(),
            "--trials",
            "2",
            "--steps",
            "50",
        ])
        .args(args)
        .env("LIDA_TEST_COMPONENTS", shipped().join("tools/components"))
        .env("LIDA_TEST_MODE", mode)
        .env("RUST_LOG", "warn")
        .output()
        .unwrap();
    (out, started.elapsed())
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).to_string()
}

#[test]
fn a_malformed_external_fails_the_lockstep_launch_at_once_naming_sender_port_field_and_receiver() {
    let run = run_id("malformed");
    // With the stall watchdog at its default (10 s): the decode error comes first, at once.
    let (out, took) = misbehaving_launch("malformed", &run, &[]);
    let said = stderr(&out);
    // Reported, not asserted (tests assert no wall-clock times): the goal is within 15 s.
    eprintln!(
        "the malformed-external launch exited {:?} after {took:.1?}",
        out.status.code()
    );
    assert_eq!(out.status.code(), Some(1), "{said}");
    for word in [
        "component `global_workspace`",
        "component `attention`",
        "port `coalition`",
        "missing field `codelet`",
    ] {
        assert!(said.contains(word), "`{word}` in: {said}");
    }
    assert_eq!(
        said.matches("missing field `codelet`").count(),
        1,
        "said once: {said}"
    );
    assert!(!said.contains("no progress"), "not the watchdog: {said}");
    assert_no_orphans(&run);
}

#[test]
fn a_malformed_external_in_free_run_is_dropped_and_counted() {
    let run = run_id("malformed-free");
    let (out, _) = misbehaving_launch("malformed", &run, &["--free-run", "10", "--json"]);
    let report: serde_json::Value = serde_json::from_str(&ok(out, "free-run launch")).unwrap();
    assert!(
        report["dropped_messages"].as_u64().unwrap_or(0) > 0,
        "the bad coalitions are counted: {report}"
    );
    assert_no_orphans(&run);
}

#[test]
fn a_stalled_lockstep_launch_names_the_port_and_stamp_it_waits_for() {
    let run = run_id("silent");
    let (out, took) = misbehaving_launch("silent", &run, &["--stall-timeout", "2"]);
    let said = stderr(&out);
    eprintln!("the stalled launch exited after {took:.1?}");
    assert_eq!(out.status.code(), Some(1), "{said}");
    assert!(
        said.contains("no progress for 2 s")
            && said.contains(
                "`attention/coalition` not published for trial 0 step 5 (awaited by \
                 `global_workspace`)"
            )
            && said.contains("no answer from `attention`"),
        "{said}"
    );
    assert_no_orphans(&run);
}

#[test]
fn a_mute_external_is_named_after_the_ready_timeout() {
    let run = run_id("mute");
    let (out, took) = misbehaving_launch("mute", &run, &["--ready-timeout", "3"]);
    let said = stderr(&out);
    eprintln!("the mute-external launch exited after {took:.1?} (--ready-timeout 3)");
    assert_eq!(out.status.code(), Some(1), "{said}");
    assert!(
        said.contains("not up after 3 s (--ready-timeout): attention"),
        "{said}"
    );
    assert_no_orphans(&run);
}

#[test]
fn an_external_that_ignores_stop_is_killed_and_named_and_the_run_stands() {
    let run = run_id("deaf");
    let (out, _) = misbehaving_launch("deaf", &run, &["--json"]);
    let said = stderr(&out);
    assert!(out.status.success(), "the run's results are in: {said}");
    assert!(
        said.contains("`attention` did not stop within 5 s of control/stop: killed"),
        "{said}"
    );
    assert_no_orphans(&run);
}

/// Declares a token `lida/<run>/alive/stranger` on the router at `endpoint` for half a second
/// and undeclares it; returns once it is gone.
fn strangers_token(endpoint: &str, run: &str) {
    let script = format!(
        r#"
import json, time, zenoh
conf = zenoh.Config()
conf.insert_json5("mode", '"client"')
conf.insert_json5("connect/endpoints", json.dumps(["{endpoint}"]))
session = zenoh.open(conf)
token = session.liveliness().declare_token("lida/{run}/alive/stranger")
time.sleep(0.5)
token.undeclare()
session.close()
"#
    );
    let status = Command::new("python3").args(["-c", &script]).status();
    assert!(status.unwrap().success(), "the stranger's token");
}

/// What disturbs a launched run mid-run.
#[derive(Clone, Copy, Debug)]
enum Disturbance {
    /// Its `lida view` child (of `--view`) is killed with SIGKILL.
    KilledViewer,
    /// A token `lida/<run>/alive/stranger` comes and goes.
    StrangersToken,
}

/// The pid of `run`'s viewer process, if it is up.
fn viewer_of(run: &str) -> Option<u32> {
    processes_of(run).into_iter().find(|pid| {
        std::fs::read(format!("/proc/{pid}/cmdline"))
            .is_ok_and(|c| String::from_utf8_lossy(&c).contains("\0view\0"))
    })
}

/// Starts a launch of `run` with `args`, disturbs it by `how` once its trace grows, checks
/// that the launch was still running after the disturbance (so it was mid-run), and returns
/// the launch's output.
fn disturbed_launch(run: &str, trace: &Path, args: &[&str], how: Disturbance) -> Output {
    let endpoint = free_endpoint();
    let view: &[&str] = match how {
        Disturbance::KilledViewer => &["--view", "--port", "0"],
        Disturbance::StrangersToken => &[],
    };
    let mut launch = lida()
        .args(["launch", "--run-id", run, "--listen", &endpoint])
        .args(view)
        .args(args)
        .arg("--trace")
        .arg(trace)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    common::wait_for_trace(trace, &format!("no trace from {run}"));
    let deadline = Instant::now() + Duration::from_secs(60);
    match how {
        Disturbance::KilledViewer => {
            let viewer = loop {
                if let Some(pid) = viewer_of(run) {
                    break pid;
                }
                assert!(Instant::now() < deadline, "no viewer of {run}");
                std::thread::sleep(Duration::from_millis(20));
            };
            Command::new("kill")
                .args(["-KILL", &viewer.to_string()])
                .status()
                .unwrap();
            while viewer_of(run) == Some(viewer) {
                std::thread::sleep(Duration::from_millis(20));
            }
        }
        Disturbance::StrangersToken => strangers_token(&endpoint, run),
    }
    assert!(
        launch.try_wait().unwrap().is_none(),
        "the run ended before the disturbance ({how:?}) was over: not mid-run"
    );
    launch.wait_with_output().unwrap()
}

/// The trace of a lockstep launch disturbed by `how` is that of the same run undisturbed.
fn lockstep_trace_survives(how: Disturbance) {
    let dir = tempfile::tempdir().unwrap();
    let args = ["--seed", "5", "--trials", "2", "--steps", "2500"];
    let plain = dir.path().join("plain.jsonl");
    ok(
        lida()
            .arg("run")
            .args(args)
            .arg("--trace")
            .arg(&plain)
            .output()
            .unwrap(),
        "lida run",
    );
    let (run, disturbed) = (run_id("disturbed"), dir.path().join("disturbed.jsonl"));
    let out = disturbed_launch(&run, &disturbed, &args, how);
    assert!(out.status.success(), "{how:?}: {}", stderr(&out));
    assert!(
        std::fs::read(&plain).unwrap() == std::fs::read(&disturbed).unwrap(),
        "{how:?}: the disturbed launch's trace is the undisturbed run's"
    );
    assert_no_orphans(&run);
}

/// A free-run launch disturbed by `how` finishes with exit 0.
fn free_run_finishes(how: Disturbance) {
    let dir = tempfile::tempdir().unwrap();
    let args = ["--seed", "5", "--trials", "2", "--steps", "400"];
    let run = run_id("disturbed-free");
    let trace = dir.path().join("free.jsonl");
    let out = disturbed_launch(
        &run,
        &trace,
        &[&args[..], &["--free-run", "4"]].concat(),
        how,
    );
    assert!(out.status.success(), "{how:?}: {}", stderr(&out));
    assert_no_orphans(&run);
    // Each update learns from what its command did: the broadcast of the step after it. (The
    // SMS once rewarded its last command from the newest broadcast it held, sensed before
    // that command moved anything, so every next state was the state chosen in.)
    let updates: Vec<serde_json::Value> = std::fs::read_to_string(&trace)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let moved = updates
        .iter()
        .filter(|u| u["next_state"] != u["state"])
        .count();
    assert!(
        moved * 10 >= updates.len() && updates.len() > 100,
        "{how:?}: {moved} of {} updates have a next state other than their own",
        updates.len()
    );
}

#[test]
fn a_killed_viewer_leaves_the_lockstep_trace_unchanged() {
    lockstep_trace_survives(Disturbance::KilledViewer);
}

#[test]
fn a_strangers_token_leaves_the_lockstep_trace_unchanged() {
    lockstep_trace_survives(Disturbance::StrangersToken);
}

#[test]
fn a_killed_viewer_leaves_a_free_run_to_finish() {
    free_run_finishes(Disturbance::KilledViewer);
}

#[test]
fn a_strangers_token_leaves_a_free_run_to_finish() {
    free_run_finishes(Disturbance::StrangersToken);
}

#[test]
fn a_bare_file_name_graph_runs_its_externals_in_its_folder() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(
        shipped().join("tools/components/attention.py"),
        dir.path().join("attention.py"),
    )
    .unwrap();
    graph_with(dir.path(), "g.toml", r#"["python3", "attention.py"]"#);
    let out = lida()
        .current_dir(dir.path())
        .args(["run", "--graph", "g.toml", "--trials", "1", "--steps", "20"])
        .output()
        .unwrap();
    ok(out, "lida run --graph g.toml in the graph's folder");
}

#[test]
fn a_spawn_error_names_the_folder_and_the_command() {
    let dir = tempfile::tempdir().unwrap();
    graph_with(dir.path(), "g.toml", r#"["no-such-program-here", "x.py"]"#);
    let out = lida()
        .current_dir(dir.path())
        .args(["run", "--graph", "g.toml", "--trials", "1", "--steps", "20"])
        .output()
        .unwrap();
    let said = stderr(&out);
    assert!(!out.status.success());
    let folder = std::fs::canonicalize(dir.path()).unwrap();
    assert!(
        said.contains("component `attention`")
            && said.contains("`no-such-program-here x.py`")
            && (said.contains(&folder.display().to_string())
                || said.contains(&dir.path().display().to_string()))
            && said.contains("no program `no-such-program-here`"),
        "{said}"
    );
}

#[test]
fn extends_from_an_empty_folder_finds_the_shipped_bases_and_names_every_path_tried() {
    let dir = tempfile::tempdir().unwrap();
    let (agent, world) = (dir.path().join("mine.toml"), dir.path().join("arena.toml"));
    std::fs::write(&agent, "extends = \"dynamic.toml\"\n").unwrap();
    std::fs::write(&world, "extends = \"paper_arena.toml\"\n").unwrap();
    let out = lida()
        .current_dir(dir.path())
        .args(["run", "--agent", "mine.toml", "--world", "arena.toml"])
        .args(["--trials", "1", "--steps", "20"])
        .output()
        .unwrap();
    ok(out, "a file outside the checkout extending shipped ones");
    std::fs::write(&agent, "# mine\nextends = \"nosuch.toml\"\n").unwrap();
    let out = lida()
        .current_dir(dir.path())
        .args(["run", "--agent", "mine.toml", "--world", "arena.toml"])
        .args(["--trials", "1", "--steps", "20"])
        .output()
        .unwrap();
    let said = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{said}");
    for word in [
        "mine.toml:2",
        "nosuch.toml",
        "<built-in>/agent_configs/nosuch.toml",
        "<built-in>/world_configs/nosuch.toml",
    ] {
        assert!(said.contains(word), "`{word}` in: {said}");
    }
}

/// Runs `lida args` with its standard output closed before it prints: it must end without a
/// panic (`failed printing to stdout: Broken pipe` at a58068f) and without an error.
fn with_closed_stdout(args: &[&str]) {
    let mut child = lida()
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let said = stderr(&out);
    assert!(
        !said.contains("panicked") && out.status.code() != Some(101),
        "lida {}: {said}",
        args.join(" ")
    );
    assert!(
        out.status.success(),
        "lida {} | head: {said}",
        args.join(" ")
    );
}

#[test]
fn every_printing_command_exits_quietly_when_its_reader_goes() {
    let dir = tempfile::tempdir().unwrap();
    let recording = dir.path().join("r.mcap");
    let short = ["--trials", "1", "--steps", "5"];
    let out = lida()
        .arg("run")
        .args(short)
        .arg("--record")
        .arg(&recording)
        .output()
        .unwrap();
    ok(out, "a recording to inspect");
    let file = recording.to_str().unwrap();
    let graph = shipped().join("agent_configs/graphs/lida_cycle.toml");
    let graph = graph.to_str().unwrap();
    for args in [
        vec!["run", "--trials", "1", "--steps", "5"],
        vec!["run", "--json", "--trials", "1", "--steps", "5"],
        vec!["graph", "--schema", "Coalition"],
        vec!["graph", "--graph", graph],
        vec!["policies"],
        vec!["inspect", file],
        vec!["inspect", "--json", file],
        vec!["replay", "--verify", file],
        vec!["--help"],
        vec!["run", "--help"],
    ] {
        with_closed_stdout(&args);
    }
}

/// A missing report dir or MCAP exited 1, a missing config 2 (a58068f): now 2 for all.
#[test]
fn unreadable_or_wrong_format_inputs_exit_2_before_anything_starts() {
    let dir = tempfile::tempdir().unwrap();
    let notes = dir.path().join("notes.txt");
    std::fs::write(&notes, "not a recording\n").unwrap();
    let notes = notes.to_str().unwrap();
    let missing = dir.path().join("missing.mcap");
    let missing = missing.to_str().unwrap();
    let nodir = dir.path().join("no-such-sweep");
    for args in [
        vec!["inspect", notes],
        vec!["inspect", missing],
        vec!["replay", notes],
        vec!["replay", "--verify", missing],
        vec!["report", nodir.to_str().unwrap()],
        vec!["report", dir.path().to_str().unwrap()],
    ] {
        let out = lida().args(&args).output().unwrap();
        let said = stderr(&out);
        assert_eq!(
            out.status.code(),
            Some(2),
            "lida {}: {said}",
            args.join(" ")
        );
        assert!(
            said.starts_with("error: ") && said.lines().count() == 1,
            "{said}"
        );
    }
}

/// `replay notes.txt` started a router before it read the file (a58068f): with the router's
/// port taken, it failed on the port, not on the file.
#[test]
fn replay_reads_the_file_before_it_starts_a_router() {
    let dir = tempfile::tempdir().unwrap();
    let notes = dir.path().join("notes.txt");
    std::fs::write(&notes, "not a recording\n").unwrap();
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let endpoint = format!("tcp/{}", taken.local_addr().unwrap());
    let out = lida()
        .arg("replay")
        .arg(&notes)
        .args(["--listen", &endpoint])
        .output()
        .unwrap();
    let said = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{said}");
    assert!(
        said.contains("notes.txt") && !said.contains(&endpoint) && !said.contains("router"),
        "the file is refused before any router: {said}"
    );
}

/// Events appeared nowhere: not in the trace nor the JSON report (a58068f).
#[test]
fn an_event_is_named_on_the_first_update_it_affects_and_in_its_trials_report() {
    let dir = tempfile::tempdir().unwrap();
    let trace = dir.path().join("trace.jsonl");
    let out = lida()
        .args([
            "run",
            "--world",
            "world_configs/heavy_boxes_at_4.toml",
            "--json",
        ])
        .args(["--trials", "5", "--steps", "40", "--trace"])
        .arg(&trace)
        .output()
        .unwrap();
    let report: serde_json::Value = serde_json::from_str(&ok(out, "lida run")).unwrap();
    let words = "trial 3 step 0: box.*.mass = 1000";
    let trials = report["trials"].as_array().unwrap();
    for (i, trial) in trials.iter().enumerate() {
        let events = &trial["metrics"]["events"];
        match i {
            3 => assert_eq!(events, &serde_json::json!([words]), "trial {i}"),
            _ => assert!(events.is_null(), "trial {i}: {events}"),
        }
    }
    let lines: Vec<serde_json::Value> = std::fs::read_to_string(&trace)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let marked: Vec<usize> = (0..lines.len())
        .filter(|&i| lines[i].get("event").is_some())
        .collect();
    let first_affected = lines.iter().position(|l| l["trial"].as_u64() >= Some(3));
    assert_eq!(marked.len(), 1, "one event, named once");
    assert_eq!(Some(marked[0]), first_affected);
    assert_eq!(lines[marked[0]]["event"], words);
}

/// A recorded free-run launch in `dir`, started outside any checkout (so the revision comes
/// from the build, not the working directory); the recording, after its run is checked for
/// orphans.
fn free_run_recording(dir: &Path, tag: &str) -> PathBuf {
    let file = dir.join("free.mcap");
    let run = run_id(tag);
    let out = lida()
        .current_dir(dir)
        .args(["launch", "--run-id", &run, "--listen", &free_endpoint()])
        .args([
            "--trials",
            "1",
            "--steps",
            "40",
            "--free-run",
            "10",
            "--record",
        ])
        .arg(&file)
        .output()
        .unwrap();
    ok(out, "a recorded free-run");
    assert_no_orphans(&run);
    file
}

/// `lida inspect` showed `git_revision =` empty (a58068f).
#[test]
fn a_recording_carries_the_git_revision() {
    let dir = tempfile::tempdir().unwrap();
    let file = free_run_recording(dir.path(), "revision");
    let out = lida().arg("inspect").arg(&file).output().unwrap();
    let said = ok(out, "lida inspect");
    let revision = said
        .lines()
        .find_map(|l| l.trim().strip_prefix("git_revision = "))
        .unwrap_or_default();
    assert_eq!(revision.len(), 40, "a git revision in: {said}");
}

/// A free-run recording's `--verify` said `diverged at trial 0 step 0` (a58068f).
#[test]
fn a_free_run_recording_is_marked_and_verify_refuses_it_plainly() {
    let dir = tempfile::tempdir().unwrap();
    let file = free_run_recording(dir.path(), "free-rec");
    let out = lida()
        .args(["replay", "--verify"])
        .arg(&file)
        .output()
        .unwrap();
    let said = stderr(&out);
    assert!(!out.status.success());
    assert!(
        said.contains("is the recording of a free-run")
            && said.contains("only lockstep recordings verify"),
        "{said}"
    );
    let out = lida().arg("inspect").arg(&file).output().unwrap();
    let said = ok(out, "lida inspect");
    assert!(said.contains("free-run"), "marked: {said}");
}

/// Trials counted from 1 in the table and from 0 everywhere else (a58068f).
#[test]
fn trials_count_from_0_in_the_table_as_everywhere() {
    let out = lida()
        .args(["run", "--trials", "2", "--steps", "5"])
        .output()
        .unwrap();
    let printed = ok(out, "lida run");
    let rows: Vec<&str> = printed
        .lines()
        .skip_while(|l| !l.starts_with("trial"))
        .skip(1)
        .take_while(|l| !l.starts_with("total"))
        .filter_map(|l| l.split_whitespace().next())
        .collect();
    assert_eq!(rows, ["0", "1"], "{printed}");
}

/// Externals were missing from live `lida topic list` and `lida graph` (a58068f).
#[test]
fn externals_appear_in_live_topic_list_and_graph() {
    let dir = tempfile::tempdir().unwrap();
    let (run, endpoint) = (run_id("listed"), free_endpoint());
    let trace = dir.path().join("trace.jsonl");
    let graph = shipped().join("agent_configs/graphs/python_attention.toml");
    let mut launch = lida()
        .args([
            "launch",
            "--graph",
            graph.to_str().unwrap(),
            "--run-id",
            &run,
        ])
        .args([
            "--listen", &endpoint, "--trials", "1", "--steps", "20000", "--trace",
        ])
        .arg(&trace)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    common::wait_for_trace(&trace, "the run did not start");
    let listed = ok(
        lida()
            .args(["topic", "list", "--connect", &endpoint])
            .output()
            .unwrap(),
        "lida topic list",
    );
    let graphed = ok(
        lida()
            .args(["graph", "--connect", &endpoint])
            .output()
            .unwrap(),
        "lida graph",
    );
    Command::new("kill")
        .args(["-INT", &launch.id().to_string()])
        .status()
        .unwrap();
    let _ = launch.wait();
    assert!(
        listed.contains(&format!("lida/{run}/attention/coalition  [Coalition]")),
        "{listed}"
    );
    assert!(
        graphed
            .lines()
            .any(|l| l.trim_start().starts_with("attention") && l.contains("alive")),
        "{graphed}"
    );
    assert_no_orphans(&run);
}
