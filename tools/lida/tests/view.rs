//! Watching runs live in Foxglove: a Python client (the `websockets` package, subprotocol
//! `foxglove.sdk.v1`) connects to `lida run --view` and `lida launch --view`, takes the
//! advertised channels, subscribes, decodes the scene (protobuf) and the β of every update;
//! the β it hears are the trace's, and the trace with a viewer (attached throughout, or gone
//! mid-run) is byte for byte the trace without one. `lida replay --view` is driven through the
//! PlaybackControl capability (`playback_client.py`): pause, seek to trial 1, 4x.

mod common;

use common::{assert_no_orphans, free_endpoint, lida, ok, root, run_id, trace_betas};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;

/// Kills and reaps a child when dropped (a failed assertion leaves nothing running).
struct Reaped(Child);

impl Drop for Reaped {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Starts `cmd` with its stderr read line by line; returns the child, the port of the
/// `foxglove: ws://HOST:PORT` line it printed, and the rest of its stderr as it comes.
fn start_viewed(cmd: &mut Command) -> (Reaped, u16, mpsc::Receiver<String>) {
    let mut child = Reaped(
        cmd.stderr(Stdio::piped())
            .stdout(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let (port, rx) = common::viewer_port(child.0.stderr.take().unwrap());
    (child, port, rx)
}

/// The Python client on `port` (leaving after `leave_after` data messages, if given).
fn client(port: u16, leave_after: Option<u32>) -> Child {
    let mut cmd = Command::new("python3");
    cmd.arg(root().join("tests/python/view_client.py"))
        .arg(port.to_string());
    if let Some(n) = leave_after {
        cmd.args(["--leave-after", &n.to_string()]);
    }
    cmd.stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Waits for `child` to succeed; the rest of its stderr names why if it did not.
fn succeeded(mut child: Reaped, stderr: &mpsc::Receiver<String>, what: &str) {
    let status = child.0.wait().unwrap();
    let rest: Vec<String> = stderr.try_iter().collect();
    assert!(status.success(), "{what}: {status}; {rest:?}");
}

fn heard(client: Child) -> serde_json::Value {
    let out = client.wait_with_output().unwrap();
    serde_json::from_str(&ok(out, "view_client.py")).unwrap()
}

/// The arguments of the runs here: two short trials, a trace.
fn run_args<'c>(cmd: &'c mut Command, trace: &Path) -> &'c mut Command {
    cmd.args(["--trials", "2", "--steps", "40", "--seed", "5"])
        .arg("--trace")
        .arg(trace)
}

/// What every client that stayed must have heard: the channels, a scene drawn with the
/// SDK's protobuf, a transform per frame, every β of the trace in order.
fn assert_heard_the_run(heard: &serde_json::Value, trace: &Path) {
    let channels = &heard["channels"];
    assert_eq!(channels["/lida/scene"], "protobuf", "{channels}");
    assert_eq!(channels["/lida/tf"], "protobuf", "{channels}");
    assert_eq!(channels["/lida/fsm/pusher"], "json", "{channels}");
    assert_eq!(channels["/lida/trial"], "json", "{channels}");
    assert_eq!(heard["counts"]["/lida/scene"], 2 * 41);
    assert_eq!(heard["counts"]["/lida/tf"], 2 * 41);
    assert_eq!(heard["counts"]["/lida/trial"], 2);
    assert_eq!(
        heard["scene_entities"],
        serde_json::json!(["walls", "boxes", "robot"])
    );
    let betas = trace_betas(trace);
    assert!(!betas.is_empty(), "the run made no update");
    assert_eq!(heard["beta"], serde_json::Value::Array(betas));
}

#[test]
fn a_foxglove_client_of_lida_run_hears_every_beta_of_the_trace() {
    let dir = tempfile::tempdir().unwrap();
    let (plain, viewed) = (
        dir.path().join("plain.jsonl"),
        dir.path().join("viewed.jsonl"),
    );
    ok(
        run_args(lida().arg("run"), &plain).output().unwrap(),
        "lida run",
    );
    let (run, port, stderr) = start_viewed(run_args(lida().arg("run"), &viewed).args([
        "--view",
        "--port",
        "0",
        "--view-wait",
    ]));
    let client = client(port, None);
    succeeded(run, &stderr, "lida run --view");
    assert_heard_the_run(&heard(client), &viewed);
    assert_eq!(
        std::fs::read(&plain).unwrap(),
        std::fs::read(&viewed).unwrap()
    );
}

/// `lida launch --view` of run `run` into `trace`, with `client_leaves_after` as the client.
fn launch_viewed(run: &str, trace: &Path, leave_after: Option<u32>) -> serde_json::Value {
    let (launch, port, stderr) = start_viewed(
        run_args(lida().arg("launch"), trace)
            .args(["--run-id", run, "--listen", &free_endpoint()])
            .args(["--view", "--port", "0", "--view-wait"]),
    );
    let client = client(port, leave_after);
    succeeded(launch, &stderr, "lida launch --view");
    let heard = heard(client);
    assert_no_orphans(run);
    heard
}

#[test]
fn a_foxglove_client_of_lida_launch_hears_every_beta_and_changes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let (plain, viewed) = (
        dir.path().join("plain.jsonl"),
        dir.path().join("viewed.jsonl"),
    );
    let run = run_id("view-plain");
    ok(
        run_args(lida().arg("launch"), &plain)
            .args(["--run-id", &run, "--listen", &free_endpoint()])
            .output()
            .unwrap(),
        "lida launch",
    );
    assert_no_orphans(&run);
    let heard = launch_viewed(&run_id("viewed"), &viewed, None);
    assert_heard_the_run(&heard, &viewed);
    assert_eq!(
        std::fs::read(&plain).unwrap(),
        std::fs::read(&viewed).unwrap()
    );
}

#[test]
fn a_viewer_that_leaves_mid_run_changes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let (plain, viewed) = (
        dir.path().join("plain.jsonl"),
        dir.path().join("left.jsonl"),
    );
    ok(
        run_args(lida().arg("run"), &plain).output().unwrap(),
        "lida run",
    );
    let heard = launch_viewed(&run_id("view-left"), &viewed, Some(40));
    // It left after 40 messages: a few cycles of the first trial, none of the trial ends.
    let counted: u64 = heard["counts"]
        .as_object()
        .unwrap()
        .values()
        .map(|v| v.as_u64().unwrap())
        .sum();
    assert_eq!(counted, 40, "{heard}");
    assert!(heard["counts"].get("/lida/trial").is_none(), "{heard}");
    // The launched trace equals the in-process one (launch = run), so the viewer that left
    // changed nothing.
    assert_eq!(
        std::fs::read(&plain).unwrap(),
        std::fs::read(&viewed).unwrap()
    );
}

#[test]
fn a_taken_port_is_an_error_naming_it() {
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = taken.local_addr().unwrap().port().to_string();
    let out = lida()
        .args([
            "run", "--trials", "1", "--steps", "5", "--view", "--port", &port,
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains(&format!("127.0.0.1:{port}")), "{stderr}");
}

#[test]
fn a_foxglove_client_of_lida_replay_hears_the_recorded_run() {
    let dir = tempfile::tempdir().unwrap();
    let (trace, file) = (dir.path().join("run.jsonl"), dir.path().join("run.mcap"));
    ok(
        run_args(lida().arg("run"), &trace)
            .arg("--record")
            .arg(&file)
            .output()
            .unwrap(),
        "lida run --record",
    );
    // As fast as it goes: the run's few hundred messages fit the SDK's backlog of a client.
    let (replay, port, stderr) = start_viewed(lida().arg("replay").arg(&file).args([
        "--view",
        "--port",
        "0",
        "--view-wait",
        "--speed",
        "0",
    ]));
    let client = client(port, None);
    succeeded(replay, &stderr, "lida replay --view");
    assert_heard_the_run(&heard(client), &trace);
}

/// The data messages `heard` in `step` of the playback client: (wall s, log time ns, topic,
/// trial).
fn heard_in(heard: &serde_json::Value, step: &str) -> Vec<(f64, u64, String, Option<u64>)> {
    heard["heard"][step]
        .as_array()
        .map(|v| {
            v.iter()
                .map(|m| {
                    let t = m[1].as_u64().unwrap();
                    (m[0].as_f64().unwrap(), t, m[2].to_string(), m[3].as_u64())
                })
                .collect()
        })
        .unwrap_or_default()
}

/// Virtual time per wall time over `messages`, from the first heard a quarter of a second
/// into them (past what a start may send at once) to the last.
fn pace(messages: &[(f64, u64, String, Option<u64>)], what: &str) -> f64 {
    let settled = messages.first().map_or(0.0, |m| m.0 + 0.25);
    let messages: Vec<_> = messages.iter().filter(|m| m.0 >= settled).collect();
    assert!(messages.len() >= 20, "{what}: {} messages", messages.len());
    let (first, last) = (messages[0], messages[messages.len() - 1]);
    (last.1 - first.1) as f64 * 1e-9 / (last.0 - first.0)
}

#[test]
fn replay_view_plays_pauses_seeks_and_plays_four_times_as_fast() {
    let dir = tempfile::tempdir().unwrap();
    let (trace, file) = (dir.path().join("run.jsonl"), dir.path().join("run.mcap"));
    ok(
        lida()
            .args(["run", "--trials", "3", "--steps", "200", "--seed", "5"])
            .arg("--trace")
            .arg(&trace)
            .arg("--record")
            .arg(&file)
            .output()
            .unwrap(),
        "lida run --record",
    );
    let (replay, port, stderr) = start_viewed(lida().arg("replay").arg(&file).args([
        "--view",
        "--port",
        "0",
        "--view-wait",
    ]));
    let client = Command::new("python3")
        .arg(root().join("tests/python/playback_client.py"))
        .arg(port.to_string())
        .arg(&file)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let report: serde_json::Value = serde_json::from_str(&ok(
        client.wait_with_output().unwrap(),
        "playback_client.py",
    ))
    .unwrap();
    // The client left: the replay it controlled ends by itself.
    succeeded(replay, &stderr, "lida replay --view");

    let caps = report["capabilities"].to_string();
    assert!(
        caps.contains("\"playbackControl\"") && caps.contains("\"time\""),
        "{caps}"
    );
    let rec = &report["recorded"];
    assert_eq!(report["data_start"], rec["start"], "{report}");
    assert_eq!(report["data_end"], rec["end"], "{report}");
    let states = &report["states"];
    for (step, status) in [
        ("play", "playing"),
        ("pause", "paused"),
        ("seek", "paused"),
        ("play4", "playing"),
    ] {
        assert_eq!(states[step]["status"], status, "{step}: {states}");
        assert_eq!(states[step]["request_id"], step, "{states}");
    }
    assert_eq!(states["play"]["time"], rec["start"], "{states}");

    // Pause holds: nothing later than the paused clock comes while paused.
    let paused_at = states["pause"]["time"].as_u64().unwrap();
    let late: Vec<_> = heard_in(&report, "pause")
        .into_iter()
        .filter(|m| m.1 > paused_at)
        .collect();
    assert!(
        late.is_empty(),
        "sent while paused at {paused_at}: {late:?}"
    );
    assert!(
        heard_in(&report, "seek").is_empty(),
        "sent while paused after the seek"
    );

    // The seek lands on trial 1's first cycle, and playing goes on from there in trial 1.
    let trial1 = rec["trial1"].as_u64().unwrap();
    assert!(
        trial1 > paused_at,
        "the pause was in trial 0: {paused_at} < {trial1}"
    );
    assert_eq!(states["seek"]["time"], trial1, "{states}");
    assert_eq!(states["seek"]["did_seek"], true, "{states}");
    let fast = heard_in(&report, "play4");
    assert_eq!(fast.first().map(|m| m.1), Some(trial1), "{fast:?}");
    assert!(fast.iter().all(|m| m.1 >= trial1), "{fast:?}");
    assert!(fast.iter().all(|m| m.3.is_none_or(|t| t == 1)), "{fast:?}");
    assert!(fast.iter().any(|m| m.3 == Some(1)), "{fast:?}");

    // 4x plays four times as fast as 1x (within 20%), both measured here, on virtual time
    // against this machine's wall time.
    let (slow, quick) = (pace(&heard_in(&report, "play"), "1x"), pace(&fast, "4x"));
    let ratio = quick / slow;
    assert!(
        (3.2..=4.8).contains(&ratio),
        "4x against 1x: {quick:.3} / {slow:.3} = {ratio:.3}"
    );
}
