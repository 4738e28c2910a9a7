//! Runs that survive faults without changing their result: each of the nine components
//! SIGKILLed once at a random step of a `lida launch --restart` (seed 5, 4 trials × 300
//! steps), a launcher SIGKILLed and its run finished by `lida launch --resume`, and `lida run
//! --resume` in process. Every trace and report is byte-identical to an undisturbed run's.

mod common;

use common::{assert_no_orphans, lida, ok, processes_of, run_id};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

const STEPS: u32 = 300;
const TRIALS: u32 = 4;

fn protocol() -> Vec<String> {
    ["--seed", "5", "--trials", "4", "--steps", "300", "--json"]
        .map(str::to_owned)
        .to_vec()
}

/// `lida launch` of the protocol as run `run`, its trace at `trace`, with `extra` arguments.
fn launch(run: &str, trace: &Path, extra: &[&str]) -> Child {
    lida()
        .arg("launch")
        .args(protocol())
        .args(["--run-id", run, "--listen", "tcp/127.0.0.1:0"])
        .args(["--trace", trace.to_str().unwrap()])
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// The report and trace of an undisturbed launch (with checkpoints taken: `--restart`).
fn undisturbed(dir: &Path) -> (serde_json::Value, Vec<u8>) {
    let run = run_id("calm");
    let trace = dir.join("calm.jsonl");
    let state = dir.join("calm-state");
    let out = launch(
        &run,
        &trace,
        &["--restart", "--state-dir", state.to_str().unwrap()],
    )
    .wait_with_output()
    .unwrap();
    let report = json(&ok(out, "undisturbed launch"));
    assert_no_orphans(&run);
    (report, std::fs::read(&trace).unwrap())
}

fn json(s: &str) -> serde_json::Value {
    serde_json::from_str(s).unwrap_or_else(|e| panic!("{e}: {s}"))
}

/// The (trial, step) of the last complete line of a trace, as one step count.
fn trace_progress(trace: &Path) -> Option<u32> {
    let text = std::fs::read_to_string(trace).ok()?;
    let line = text.lines().rev().find(|l| l.ends_with('}'))?;
    let v: serde_json::Value = serde_json::from_str(line).ok()?;
    Some(v["trial"].as_u64()? as u32 * STEPS + v["step"].as_u64()? as u32)
}

/// The pid of the node process of `run` running `component`.
fn node_of(run: &str, component: &str) -> Option<u32> {
    processes_of(run).into_iter().find(|pid| {
        let cmd = std::fs::read(format!("/proc/{pid}/cmdline")).unwrap_or_default();
        let args: Vec<&[u8]> = cmd.split(|b| *b == 0).collect();
        args.len() > 2 && args[1] == b"node" && args[2] == component.as_bytes()
    })
}

fn sigkill(pid: u32) {
    let killed = Command::new("kill")
        .args(["-KILL", &pid.to_string()])
        .status()
        .unwrap();
    assert!(killed.success(), "SIGKILL {pid}");
}

/// Waits for `child` (at most two minutes).
fn finish(mut child: Child, what: &str) -> Output {
    let deadline = Instant::now() + Duration::from_secs(120);
    while child.try_wait().unwrap().is_none() {
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("{what} did not finish");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

/// Waits until the run's trace has reached step `at` (counted over the run) and returns,
/// or panics after a minute.
fn wait_for_step(trace: &Path, at: u32, what: &str) {
    let deadline = Instant::now() + Duration::from_secs(60);
    while trace_progress(trace).is_none_or(|p| p < at) {
        assert!(
            Instant::now() < deadline,
            "{what}: the run never reached step {at}"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// A step in [1, TRIALS × STEPS − 30) drawn from the clock (printed, to rerun a failure).
fn random_step(component: &str) -> u32 {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .subsec_nanos();
    let mut x = u64::from(nanos) | 1;
    for b in component.bytes() {
        x = (x ^ u64::from(b)).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    }
    let step = 1 + (x >> 33) as u32 % (TRIALS * STEPS - 30);
    eprintln!("{component}: killed at run step {step}");
    step
}

/// Kills each of `components` once, at a random step of its own `--restart` launch, and
/// checks the launch's report and trace against an undisturbed one.
fn kill_each(components: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let (report, trace) = undisturbed(dir.path());
    assert!(!trace.is_empty());
    for component in components {
        let run = run_id(&format!("kill-{component}"));
        let path = dir.path().join(format!("{component}.jsonl"));
        let state = dir.path().join(format!("{component}-state"));
        let child = launch(
            &run,
            &path,
            &["--restart", "--state-dir", state.to_str().unwrap()],
        );
        let step = random_step(component);
        // The trace has a line only for rewarded commands: the kill lands at or just after
        // the step drawn.
        if step > 0 {
            wait_for_step(&path, step, component);
        }
        let pid = node_of(&run, component).unwrap_or_else(|| panic!("no {component} node"));
        sigkill(pid);
        let out = finish(child, component);
        let stderr = String::from_utf8_lossy(&out.stderr).to_string();
        let got = json(&ok(out, component));
        assert!(
            stderr.contains("rewinding to the start of trial"),
            "{component}: {stderr}"
        );
        assert_eq!(got, report, "{component}: the report of the restarted run");
        let got_trace = std::fs::read(&path).unwrap();
        assert!(
            got_trace == trace,
            "{component}: the trace of the restarted run differs"
        );
        assert_no_orphans(&run);
    }
}

#[test]
fn killing_perception_components_changes_nothing() {
    kill_each(&["environment", "sensory_memory", "pam"]);
}

#[test]
fn killing_attention_components_changes_nothing() {
    kill_each(&["csm", "attention", "global_workspace"]);
}

#[test]
fn killing_action_components_changes_nothing() {
    kill_each(&["procedural_memory", "action_selection", "sms"]);
}

#[test]
fn a_component_that_keeps_dying_stops_the_run_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let run = run_id("flaky");
    let path = dir.path().join("flaky.jsonl");
    let child = lida()
        .args([
            "launch",
            "--trials",
            "1000",
            "--steps",
            "300",
            "--listen",
            "tcp/127.0.0.1:0",
        ])
        .args(["--run-id", &run, "--restart", "--max-restarts", "1"])
        .args(["--trace", path.to_str().unwrap()])
        .args(["--state-dir", dir.path().join("s").to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut killed = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(90);
    let mut child = child;
    while child.try_wait().unwrap().is_none() {
        assert!(Instant::now() < deadline, "the run did not stop");
        if let Some(pid) = node_of(&run, "pam").filter(|p| !killed.contains(p)) {
            // Only once it runs: the trace grows.
            let before = trace_progress(&path);
            std::thread::sleep(Duration::from_millis(300));
            if trace_progress(&path) != before {
                sigkill(pid);
                killed.push(pid);
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = child.wait_with_output().unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(killed.len(), 2, "one restart, then the stop: {stderr}");
    assert!(
        stderr.contains("`pam` died again after 1 restart(s)"),
        "{stderr}"
    );
    assert_no_orphans(&run);
}

#[test]
fn a_killed_launcher_is_resumed_with_the_same_trace() {
    let dir = tempfile::tempdir().unwrap();
    let (report, trace) = undisturbed(dir.path());
    let run = run_id("launcher");
    let path = dir.path().join("resumed.jsonl");
    let state: PathBuf = dir.path().join("state");
    let child = launch(&run, &path, &["--state-dir", state.to_str().unwrap()]);
    // Past the start of trial 2, so that a checkpoint after the first is kept.
    wait_for_step(&path, STEPS + STEPS / 2, "the launcher");
    sigkill(child.id());
    let _ = finish(child, "the killed launcher");
    assert_no_orphans(&run);
    let out = lida()
        .args([
            "launch",
            "--json",
            "--listen",
            "tcp/127.0.0.1:0",
            "--resume",
        ])
        .arg(&state)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    let got = json(&ok(out, "lida launch --resume"));
    assert!(stderr.contains("resuming run"), "{stderr}");
    assert!(
        !stderr.contains("at trial 1 of"),
        "resumed past trial 1: {stderr}"
    );
    assert_eq!(got, report, "the resumed run's report");
    assert!(
        std::fs::read(&path).unwrap() == trace,
        "the resumed run's trace"
    );
}

#[test]
fn lida_run_resumes_from_its_state_dir_with_the_same_trace() {
    let dir = tempfile::tempdir().unwrap();
    let run = |extra: &[&str], trace: &Path| {
        let out = lida()
            .arg("run")
            .args(protocol())
            .args(["--trace", trace.to_str().unwrap()])
            .args(extra)
            .output()
            .unwrap();
        json(&ok(out, "lida run"))
    };
    let plain = dir.path().join("plain.jsonl");
    let report = run(&[], &plain);
    let state = dir.path().join("state");
    let kept = dir.path().join("kept.jsonl");
    assert_eq!(
        run(&["--state-dir", state.to_str().unwrap()], &kept),
        report
    );
    let checkpoint: serde_json::Value =
        json(&std::fs::read_to_string(state.join("checkpoint.json")).unwrap());
    assert_eq!(
        checkpoint["driver"]["trial"], 3,
        "the newest checkpoint: the last trial's"
    );
    // Resuming reruns the last trial over the finished trace: it cuts it back and writes it
    // again, the same.
    let out = lida()
        .arg("run")
        .arg("--resume")
        .arg(&state)
        .arg("--json")
        .output()
        .unwrap();
    assert_eq!(json(&ok(out, "lida run --resume")), report);
    assert!(std::fs::read(&kept).unwrap() == std::fs::read(&plain).unwrap());
    let missing = lida()
        .args(["run", "--resume"])
        .arg(dir.path().join("nothing"))
        .output()
        .unwrap();
    assert!(!missing.status.success());
    assert!(
        String::from_utf8_lossy(&missing.stderr).contains("not a run's state directory"),
        "{}",
        String::from_utf8_lossy(&missing.stderr)
    );
}

/// The independent Python reader's counts and digests of `file`'s channels, by the key below
/// `lida/<run>/` (Foxglove's topics as they are).
fn channels_of(file: &Path) -> serde_json::Value {
    let out = Command::new("python3")
        .arg(common::root().join("tests/python/read_mcap.py"))
        .arg(file)
        .output()
        .unwrap();
    let read = json(&ok(out, "python mcap"));
    let mut by_port = serde_json::Map::new();
    for (topic, count) in read["counts"].as_object().unwrap() {
        // `lida/<run>/<component>/<port>`, or a Foxglove topic (`/lida/scene`) as it is.
        let port = match topic.strip_prefix("lida/") {
            Some(rest) => rest.split_once('/').unwrap().1.to_owned(),
            None => topic.clone(),
        };
        by_port.insert(
            port,
            serde_json::json!({"count": count, "sha256": read["sha256"][topic]}),
        );
    }
    serde_json::Value::Object(by_port)
}

#[test]
fn a_recorded_restarted_run_records_each_cycle_once_and_verifies() {
    let dir = tempfile::tempdir().unwrap();
    // One run id for both (one after the other): the messages' stamps hold it.
    let run = run_id("recorded");
    let record = |tag: &str, kill: Option<&str>| {
        let (trace, file) = (
            dir.path().join(format!("{tag}.jsonl")),
            dir.path().join(format!("{tag}.mcap")),
        );
        let state = dir.path().join(format!("{tag}-state"));
        let child = launch(
            &run,
            &trace,
            &[
                "--restart",
                "--state-dir",
                state.to_str().unwrap(),
                "--record",
                file.to_str().unwrap(),
            ],
        );
        if let Some(component) = kill {
            // In the middle of the second trial.
            wait_for_step(&trace, STEPS + STEPS / 2, component);
            sigkill(node_of(&run, component).unwrap_or_else(|| panic!("no {component} node")));
        }
        let out = finish(child, tag);
        let stderr = String::from_utf8_lossy(&out.stderr).to_string();
        let report = json(&ok(out, tag));
        assert_eq!(
            kill.is_some(),
            stderr.contains("rewinding to the start of trial 1 (trials count from 0)"),
            "{stderr}"
        );
        assert_no_orphans(&run);
        (report, std::fs::read(&trace).unwrap(), file)
    };
    let (report, trace, calm) = record("rec-calm", None);
    let (got_report, got_trace, killed) = record("rec-killed", Some("sms"));
    assert_eq!(got_report, report);
    assert!(got_trace == trace, "the trace of the restarted run differs");
    let (want, got) = (channels_of(&calm), channels_of(&killed));
    // Every cycle's messages once, in order: the rewound part is not in the recording.
    for port in [
        "environment/frame",
        "environment/substeps",
        "pam/percept",
        "sms/output",
        "/lida/scene",
    ] {
        assert_eq!(got[port], want[port], "{port}");
    }
    assert_eq!(want["sms/output"]["count"], TRIALS * (STEPS + 1));
    // The rewind is marked in the recording, and `lida replay --verify` accepts it.
    assert_eq!(got["control/rewind"]["count"], 1);
    assert!(want.get("control/rewind").is_none());
    let out = lida()
        .arg("replay")
        .arg(&killed)
        .arg("--verify")
        .output()
        .unwrap();
    let said = ok(out, "lida replay --verify");
    assert!(
        said.contains(&format!("verified {} cycles", TRIALS * (STEPS + 1))),
        "{said}"
    );
    assert!(
        said.contains(
            "restarted 1 time(s), rewinding to the start of trial 1 (trials count from 0)"
        ),
        "{said}"
    );
}

#[test]
fn a_live_switch_in_a_rewound_trial_applies_again_where_it_did() {
    let dir = tempfile::tempdir().unwrap();
    let (run, endpoint) = (run_id("live-restart"), common::free_endpoint());
    let trace = dir.path().join("killed.jsonl");
    let state = dir.path().join("state");
    let child = lida()
        .arg("launch")
        .args(protocol())
        .args(["--run-id", &run, "--listen", &endpoint])
        .args(["--trace", trace.to_str().unwrap()])
        .args(["--restart", "--state-dir", state.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Early in the second trial: a live switch, then the SMS killed in the same trial.
    wait_for_step(&trace, STEPS + 20, "the live switch");
    let set = lida()
        .args(["policy", "set", "--run-id", &run, "--connect", &endpoint])
        .args(["constant", "--param", "beta=0.25"])
        .output()
        .unwrap();
    let said = ok(set, "lida policy set");
    let (trial, step) = common::switched_at(&said);
    wait_for_step(&trace, trial * STEPS + step + 30, "after the switch");
    sigkill(node_of(&run, "sms").expect("the sms node"));
    let out = finish(child, "the restarted launch");
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    ok(out, "the restarted launch");
    assert!(
        stderr.contains(&format!(
            "rewinding to the start of trial {trial} (trials count"
        )),
        "the kill fell in the switch's trial: {stderr}"
    );
    assert_no_orphans(&run);
    // The same run with the switch declared at the stamp it took effect at.
    let declared = dir.path().join("declared.toml");
    std::fs::write(
        &declared,
        format!(
            "extends = {:?}\nname = \"dynamic\"\n\n[[sms.switch]]\ntrial = {trial}\nstep = {step}\n\
             learning_rate = {{ policy = \"constant\", params = {{ beta = 0.25 }} }}\n",
            common::root().join("agent_configs/dynamic.toml").display()
        ),
    )
    .unwrap();
    let want = dir.path().join("declared.jsonl");
    let out = lida()
        .arg("run")
        .args(protocol())
        .args(["--agent", declared.to_str().unwrap()])
        .args(["--trace", want.to_str().unwrap()])
        .output()
        .unwrap();
    ok(out, "lida run with the switch declared");
    assert!(
        std::fs::read(&trace).unwrap() == std::fs::read(&want).unwrap(),
        "the restarted run's trace is not the run with the switch where it took effect"
    );
}
