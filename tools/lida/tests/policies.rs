//! Learning-rate policies without recompiling, end to end through the `lida` binary: the
//! paper's rule as a Rhai script gives the built-in `dynamic`'s trace byte for byte but the
//! `policy` field, as a Python server naming its rule byte for byte, in process and launched; bad policy configs exit 2
//! naming file:line and field; a script that misbehaves and a server that dies stop the run
//! saying so; switches, declared and live, show in the trace where they took effect, and a
//! recording with live switches verifies; the `consistency` rule's script gives the built-in's
//! trace; a live switch to a misspelt FSM is refused with a did-you-mean.

mod common;

use common::{assert_no_orphans, free_endpoint, lida, ok, root, run_id};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

const PAPER: [&str; 6] = ["--seed", "3", "--trials", "10", "--steps", "500"];

fn path(relative: &str) -> String {
    root().join(relative).display().to_string()
}

/// The trace of `command` run under `protocol`.
fn trace_of(mut command: Command, protocol: &[&str], trace: &Path) -> String {
    command.args(protocol).arg("--trace").arg(trace);
    ok(command.output().unwrap(), &format!("{command:?}"));
    std::fs::read_to_string(trace).unwrap()
}

/// `text`, a trace, with each line's `policy` field taken out.
fn without_policy(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for line in text.lines() {
        let start = line
            .find(",\"policy\":\"")
            .expect("every line names its policy");
        let end = start + 1 + line[start + 1..].find(",\"").unwrap();
        out.push_str(&line[..start]);
        out.push_str(&line[end..]);
        out.push('\n');
    }
    out
}

/// The trace of `command` run under `protocol`, with each line's `policy` field taken out.
fn trace_without_policy(command: Command, protocol: &[&str], trace: &Path) -> String {
    without_policy(&trace_of(command, protocol, trace))
}

/// The policy names of a trace, in order.
fn policies(trace: &Path) -> Vec<(u32, u32, String, String, f64)> {
    std::fs::read_to_string(trace)
        .unwrap()
        .lines()
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            (
                v["trial"].as_u64().unwrap() as u32,
                v["step"].as_u64().unwrap() as u32,
                v["fsm"].as_str().unwrap().to_owned(),
                v["policy"].as_str().unwrap().to_owned(),
                v["beta"].as_f64().unwrap(),
            )
        })
        .collect()
}

#[test]
fn the_papers_rule_as_a_script_and_as_a_python_server_gives_the_builtin_trace() {
    let dir = tempfile::tempdir().unwrap();
    let trace = |name: &str| dir.path().join(name);
    let mut builtin = lida();
    builtin.args(["run", "--agent", "agent_configs/dynamic.toml"]);
    let reference = trace_of(builtin, &PAPER, &trace("builtin.jsonl"));
    assert_eq!(reference.lines().count(), 5000, "10 × 500 updates");
    let remote_graph = path("agent_configs/graphs/python_policy.toml");
    // The script's trace names its file; the server names its rule, "dynamic", so its trace
    // is the built-in's byte for byte, `policy` field and all.
    for (agent, graph, what) in [
        ("agent_configs/dynamic_script.toml", None, "script"),
        (
            "agent_configs/dynamic_remote.toml",
            Some(&remote_graph),
            "remote",
        ),
    ] {
        let want = match graph {
            None => without_policy(&reference),
            Some(_) => reference.clone(),
        };
        let seen = |text: String| match graph {
            None => without_policy(&text),
            Some(_) => text,
        };
        let graph_args = graph.map(|g| ["--graph", g.as_str()]);
        let mut run = lida();
        run.args(["run", "--agent", agent])
            .args(graph_args.iter().flatten());
        let got = seen(trace_of(run, &PAPER, &trace(&format!("{what}-run.jsonl"))));
        assert!(got == want, "{what}, lida run: the trace differs");
        let id = run_id(what);
        let mut launch = lida();
        launch.args(["launch", "--agent", agent, "--run-id", &id]);
        launch
            .args(["--listen", &free_endpoint()])
            .args(graph_args.iter().flatten());
        let got = seen(trace_of(
            launch,
            &PAPER,
            &trace(&format!("{what}-launch.jsonl")),
        ));
        assert!(got == want, "{what}, lida launch: the trace differs");
        assert_no_orphans(&id);
    }
    let names = policies(&trace("script-run.jsonl"));
    assert!(names.iter().all(|p| p.3 == "script:policies/dynamic.rhai"));
    assert!(
        policies(&trace("remote-launch.jsonl"))
            .iter()
            .all(|p| p.3 == "dynamic")
    );
}

#[test]
fn the_consistency_rule_as_a_script_gives_the_builtin_trace() {
    // The held-out runs of experiments/consistency.toml use the script (any lida runs it);
    // the built-in must be the same rule to the last bit.
    let dir = tempfile::tempdir().unwrap();
    let mut builtin = lida();
    builtin.args(["run", "--agent", "agent_configs/consistency.toml"]);
    let want = trace_without_policy(builtin, &PAPER, &dir.path().join("builtin.jsonl"));
    assert_eq!(want.lines().count(), 5000, "10 × 500 updates");
    let mut script = lida();
    script.args(["run", "--agent", "agent_configs/consistency_script.toml"]);
    let got = trace_without_policy(script, &PAPER, &dir.path().join("script.jsonl"));
    assert!(
        got == want,
        "the script's trace differs from the built-in's"
    );
    let betas: Vec<f64> = policies(&dir.path().join("builtin.jsonl"))
        .iter()
        .map(|p| p.4)
        .collect();
    assert!(betas.iter().any(|b| *b < 0.5) && betas.iter().any(|b| *b > 0.5));
}

/// An agent file in `dir` that extends the paper's dynamic agent with `sms` (TOML lines).
fn agent(dir: &Path, name: &str, sms: &str) -> PathBuf {
    let base = root().join("agent_configs/dynamic.toml");
    let text = format!(
        "extends = {:?}\nname = \"{name}\"\n\n[sms]\n{sms}\n",
        base.display()
    );
    let file = dir.join(format!("{name}.toml"));
    std::fs::write(&file, text).unwrap();
    file
}

#[test]
fn bad_policy_configs_exit_2_naming_file_line_and_field() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("broken.rhai"),
        "fn beta(ctx) {\n  let x = ;\n}\n",
    )
    .unwrap();
    let cases = [
        (
            "unknown_policy",
            "learning_rate = { policy = \"dynamc\" }",
            "agent",
            "field `sms.learning_rate.policy`",
        ),
        (
            "unknown_param",
            "learning_rate = { policy = \"kalman\", params = { qq = 1.0 } }",
            "agent",
            "field `sms.learning_rate.params.qq`",
        ),
        (
            "syntax_error",
            "learning_rate = { policy = \"script\", script = \"broken.rhai\" }",
            "script",
            "field `sms.learning_rate.script`: syntax error",
        ),
        (
            "missing_script",
            "learning_rate = { policy = \"script\", script = \"nowhere.rhai\" }",
            "agent",
            "field `sms.learning_rate.script`",
        ),
    ];
    for (name, sms, located_in, says) in cases {
        let file = agent(dir.path(), name, sms);
        let out = lida()
            .args([
                "run",
                "--agent",
                file.to_str().unwrap(),
                "--trials",
                "1",
                "--steps",
                "5",
            ])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {stderr}");
        let at = match located_in {
            "script" => format!("{}:2:", dir.path().join("broken.rhai").display()),
            _ => format!("{}:5:", file.display()),
        };
        assert!(stderr.contains(&at), "{name}: expected {at} in {stderr}");
        assert!(
            stderr.contains(says),
            "{name}: expected {says:?} in {stderr}"
        );
    }
    let out = lida()
        .args([
            "run",
            "--agent",
            "agent_configs/dynamic_remote.toml",
            "--steps",
            "5",
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        out.status.code(),
        Some(2),
        "remote without a server: {stderr}"
    );
    assert!(stderr.contains("needs its server"), "{stderr}");
}

#[test]
fn a_script_that_gives_1_5_or_loops_forever_stops_the_run_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let scripts = [
        (
            "too_big",
            "fn beta(ctx) { if ctx.trial == 1 && ctx.step == 7 { 1.5 } else { 0.5 } }",
            "gave β = 1.5",
        ),
        (
            "runaway",
            "fn beta(ctx) { if ctx.trial == 1 && ctx.step == 7 { loop {} } 0.5 }",
            "more than max_operations = 10000 operations",
        ),
    ];
    for (name, source, says) in scripts {
        std::fs::write(dir.path().join(format!("{name}.rhai")), source).unwrap();
        let sms = format!(
            "learning_rate = {{ policy = \"script\", script = \"{name}.rhai\", max_operations = 10000 }}"
        );
        let file = agent(dir.path(), name, &sms);
        let out = lida()
            .args([
                "run",
                "--agent",
                file.to_str().unwrap(),
                "--trials",
                "2",
                "--steps",
                "50",
            ])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{name}: {stderr}");
        for part in [
            &format!("script:{name}.rhai"),
            "for FSM `",
            "at trial 1 step 7",
            says,
        ] {
            assert!(
                stderr.contains(part),
                "{name}: expected {part:?} in {stderr}"
            );
        }
        // Launched, the script's error is said once (three times at a58068f), in our words.
        let run = common::run_id(name);
        let out = lida()
            .args([
                "launch",
                "--agent",
                file.to_str().unwrap(),
                "--run-id",
                &run,
            ])
            .args([
                "--listen",
                &common::free_endpoint(),
                "--trials",
                "2",
                "--steps",
                "50",
            ])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{name} launched: {stderr}");
        assert_eq!(stderr.matches(says).count(), 1, "{name} launched: {stderr}");
        assert!(
            stderr.contains(&format!("{name}.rhai: in fn beta(ctx)")) || name == "too_big",
            "{stderr}"
        );
        common::assert_no_orphans(&run);
    }
}

/// Runs the paper's agent with a remote policy whose server fails after 300 answers as `mode`
/// says; returns (stderr, seconds from the failure to lida's exit).
fn run_with_failing_server(mode: &str) -> (String, f64) {
    let dir = tempfile::tempdir().unwrap();
    let fixture = root().join("tools/lida/tests/fixtures/policy_fails_mid_run.py");
    let graph_text =
        std::fs::read_to_string(root().join("agent_configs/graphs/python_policy.toml"))
            .unwrap()
            .replace(
                "../../tools/policies/dynamic_policy.py",
                &fixture.display().to_string(),
            );
    let graph = dir.path().join("failing.toml");
    std::fs::write(&graph, graph_text).unwrap();
    let failed_at = dir.path().join("failed_at");
    let out = lida()
        .args(["run", "--agent", "agent_configs/dynamic_remote.toml"])
        .args([
            "--graph",
            graph.to_str().unwrap(),
            "--trials",
            "2",
            "--steps",
            "500",
        ])
        .env("LIDA_TEST_POLICIES", root().join("tools/policies"))
        .env("LIDA_TEST_FAIL_AFTER", "300")
        .env("LIDA_TEST_FAIL_MODE", mode)
        .env("LIDA_TEST_FAILED_AT", &failed_at)
        .output()
        .unwrap();
    let exited = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs_f64();
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(
        out.status.code(),
        Some(1),
        "{mode}: the run must fail: {stderr}"
    );
    let failed: f64 = std::fs::read_to_string(&failed_at)
        .unwrap()
        .parse()
        .unwrap();
    (stderr, exited - failed)
}

#[test]
fn a_policy_server_that_dies_or_hangs_stops_the_run_saying_so() {
    let (killed, after_kill) = run_with_failing_server("kill");
    assert!(
        killed.contains("policy_server") || killed.contains("no policy server answers"),
        "the killed server is named: {killed}"
    );
    let (hung, after_hang) = run_with_failing_server("hang");
    assert!(
        hung.contains("no reply from the policy server") && hung.contains("2000 ms"),
        "the timeout is named: {hung}"
    );
    // Reported, not asserted (tests assert no wall-clock times): the goal is ≤ timeout_ms + 1 s
    // = 3 s.
    eprintln!("killed server: run stopped {after_kill:.3} s later; hung: {after_hang:.3} s later");
}

#[test]
fn declared_switches_show_in_the_trace_at_their_trial_and_step() {
    let dir = tempfile::tempdir().unwrap();
    let sms = "learning_rate = { policy = \"dynamic\" }\n\n\
               [[sms.switch]]\ntrial = 1\nstep = 120\nlearning_rate = { policy = \"constant\", params = { beta = 0.3 } }\n\n\
               [[sms.switch]]\ntrial = 2\nfsm = \"pusher\"\nlearning_rate = { policy = \"kalman\" }\n";
    let file = agent(dir.path(), "switching", sms);
    let trace = dir.path().join("trace.jsonl");
    let out = lida()
        .args(["run", "--agent", file.to_str().unwrap(), "--seed", "3"])
        .args([
            "--trials",
            "3",
            "--steps",
            "300",
            "--trace",
            trace.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    ok(out, "lida run with switches");
    let lines = policies(&trace);
    for (trial, step, fsm, policy, beta) in &lines {
        let want = match ((*trial, *step) >= (1, 120), *trial >= 2 && fsm == "pusher") {
            (_, true) => "kalman",
            (true, false) => "constant",
            (false, false) => "dynamic",
        };
        assert_eq!(policy, want, "trial {trial} step {step} {fsm}");
        if want == "constant" {
            assert_eq!(*beta, 0.3);
        }
    }
    let first_constant = lines.iter().find(|l| l.3 == "constant").unwrap();
    assert_eq!(
        (first_constant.0, first_constant.1),
        (1, 120),
        "the declared stamp"
    );
    assert!(lines.iter().any(|l| l.3 == "kalman") && lines.iter().any(|l| l.3 == "dynamic"));
}

#[test]
fn a_live_switch_on_a_launched_lockstep_run_shows_in_trace_and_recording_and_verifies() {
    let dir = tempfile::tempdir().unwrap();
    let (trace, recording) = (dir.path().join("trace.jsonl"), dir.path().join("run.mcap"));
    let (id, endpoint) = (run_id("liveswitch"), free_endpoint());
    let mut launch = lida()
        .args(["launch", "--run-id", &id, "--listen", &endpoint])
        .args(PAPER)
        .args([
            "--trace",
            trace.to_str().unwrap(),
            "--record",
            recording.to_str().unwrap(),
        ])
        .spawn()
        .unwrap();
    // Wait until the run is under way: its trace has lines.
    let deadline = Instant::now() + Duration::from_secs(60);
    while std::fs::metadata(&trace).map_or(0, |m| m.len()) < 10_000 && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(50));
    }
    let set = lida()
        .args(["policy", "set", "--run-id", &id, "--connect", &endpoint])
        .args(["constant", "--param", "beta=0.25"])
        .output()
        .unwrap();
    let said = ok(set, "lida policy set");
    assert!(launch.wait().unwrap().success(), "the launch");
    let (trial, step) = common::switched_at(&said);
    let lines = policies(&trace);
    let first = lines
        .iter()
        .position(|l| l.3 == "constant")
        .expect("the switch is in the trace");
    assert_eq!((lines[first].0, lines[first].1), (trial, step), "{said}");
    assert!(
        lines[first..]
            .iter()
            .all(|l| l.3 == "constant" && l.4 == 0.25)
    );
    assert!(lines[..first].iter().all(|l| l.3 == "dynamic"));
    let inspected = ok(
        lida()
            .args(["inspect", recording.to_str().unwrap()])
            .output()
            .unwrap(),
        "inspect",
    );
    assert!(
        inspected.contains(&format!("lida/{id}/sms/learning_rate/applied")),
        "{inspected}"
    );
    let verified = ok(
        lida()
            .args(["replay", recording.to_str().unwrap(), "--verify"])
            .output()
            .unwrap(),
        "replay --verify",
    );
    assert!(
        verified.contains("1 live learning-rate switch"),
        "{verified}"
    );
    assert_no_orphans(&id);
}

/// `lida policy set --fsm pushr` said only "unknown FSM" (a58068f): the refusal names the
/// closest FSM.
#[test]
fn a_live_switch_to_a_misspelt_fsm_is_refused_with_a_did_you_mean() {
    let dir = tempfile::tempdir().unwrap();
    let trace = dir.path().join("trace.jsonl");
    let (id, endpoint) = (run_id("misspelt-fsm"), free_endpoint());
    let mut launch = lida()
        .args(["launch", "--run-id", &id, "--listen", &endpoint])
        .args(["--trials", "1", "--steps", "200000", "--trace"])
        .arg(&trace)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    common::wait_for_trace(&trace, "the run did not start");
    let set = lida()
        .args(["policy", "set", "--run-id", &id, "--connect", &endpoint])
        .args(["--fsm", "pushr", "constant", "--param", "beta=0.25"])
        .output()
        .unwrap();
    Command::new("kill")
        .args(["-INT", &launch.id().to_string()])
        .status()
        .unwrap();
    let _ = launch.wait();
    let said = String::from_utf8_lossy(&set.stderr);
    assert!(!set.status.success(), "{said}");
    assert!(
        said.contains("unknown FSM `pushr`") && said.contains("did you mean `pusher`?"),
        "{said}"
    );
    assert_no_orphans(&id);
}
