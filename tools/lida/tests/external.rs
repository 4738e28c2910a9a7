//! External components: a graph with the attention codelet in Python gives the built-in
//! graph's trace byte for byte, in process and launched; an external that dies mid-run is named
//! and fails the launch; bad graphs exit 2 naming file:line and field.

mod common;

use common::{assert_no_orphans, free_endpoint, lida, ok, root, run_id};
use std::path::Path;

const PROTOCOL: [&str; 6] = ["--seed", "3", "--trials", "2", "--steps", "300"];

fn python_graph() -> String {
    root()
        .join("agent_configs/graphs/python_attention.toml")
        .display()
        .to_string()
}

fn trace_of(mut command: std::process::Command, trace: &Path, what: &str) -> Vec<u8> {
    command.args(PROTOCOL).arg("--trace").arg(trace);
    ok(command.output().unwrap(), what);
    std::fs::read(trace).unwrap()
}

#[test]
fn the_python_attention_gives_the_built_in_trace_in_process_and_launched() {
    let dir = tempfile::tempdir().unwrap();
    let mut plain = lida();
    plain.arg("run");
    let reference = trace_of(plain, &dir.path().join("run.jsonl"), "lida run");
    assert!(reference.len() > 10_000, "a real trace");
    let mut run = lida();
    run.args(["run", "--graph", &python_graph()]);
    let in_process = trace_of(run, &dir.path().join("py-run.jsonl"), "lida run --graph");
    assert!(
        in_process == reference,
        "lida run --graph python_attention.toml"
    );
    let id = run_id("pyattention");
    let mut launch = lida();
    launch.args(["launch", "--graph", &python_graph(), "--run-id", &id]);
    launch.args(["--listen", &free_endpoint()]);
    let launched = trace_of(launch, &dir.path().join("py-launch.jsonl"), "lida launch");
    assert!(
        launched == reference,
        "lida launch --graph python_attention.toml"
    );
    assert_no_orphans(&id);
}

#[test]
fn an_external_that_dies_mid_run_is_named_and_the_launch_fails() {
    let dir = tempfile::tempdir().unwrap();
    let fixture = root().join("tools/lida/tests/fixtures/dies_mid_run.py");
    let text = std::fs::read_to_string(python_graph())
        .unwrap()
        .replace(
            "../../tools/components/attention.py",
            &fixture.display().to_string(),
        )
        .replace(
            "../../tools/components/schemas",
            &root()
                .join("tools/components/schemas")
                .display()
                .to_string(),
        );
    let graph = dir.path().join("dying.toml");
    std::fs::write(&graph, text).unwrap();
    let died_at = dir.path().join("died_at");
    let id = run_id("dying");
    let out = lida()
        .args([
            "launch",
            "--graph",
            graph.to_str().unwrap(),
            "--run-id",
            &id,
        ])
        .args([
            "--listen",
            &free_endpoint(),
            "--trials",
            "2",
            "--steps",
            "300",
        ])
        .env("LIDA_TEST_COMPONENTS", root().join("tools/components"))
        .env("LIDA_TEST_DIE_AFTER", "100")
        .env("LIDA_TEST_DIED_AT", &died_at)
        .output()
        .unwrap();
    let exited = std::time::SystemTime::now();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "the launch must fail: {stderr}");
    assert!(
        stderr.contains("component `attention` died"),
        "the launcher names it: {stderr}"
    );
    let died: f64 = std::fs::read_to_string(&died_at).unwrap().parse().unwrap();
    let now = exited
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs_f64();
    // Reported, not asserted (tests assert no wall-clock times): the goal is < 1 s.
    eprintln!(
        "from the external's death to the launch's exit: {:.3} s",
        now - died
    );
    assert_no_orphans(&id);
}

#[test]
fn bad_graphs_exit_2_naming_file_line_and_field() {
    let corpus = root().join("tests/data/graphs");
    let mut checked = 0;
    for entry in std::fs::read_dir(&corpus).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        if !name.starts_with("invalid-") {
            continue;
        }
        for command in ["graph", "run", "launch"] {
            let out = lida()
                .args([command, "--graph", path.to_str().unwrap()])
                .args(
                    ["--trials", "1", "--steps", "1"]
                        .iter()
                        .filter(|_| command != "graph"),
                )
                .output()
                .unwrap();
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(2), "{command} {name}: {stderr}");
            // `FILE:LINE`: the file's name, then the line's number.
            let at = format!("{}:", path.display());
            let line = stderr
                .split(&at)
                .nth(1)
                .is_some_and(|rest| rest.starts_with(|c: char| c.is_ascii_digit()));
            assert!(
                line && stderr.contains("field `"),
                "{command} {name}: {stderr}"
            );
        }
        checked += 1;
    }
    assert!(checked >= 10, "{checked} bad graphs");
}

/// `python3` with this checkout's `lida_component` first on its path.
fn python() -> std::process::Command {
    let mut c = std::process::Command::new("python3");
    c.current_dir(root())
        .env("PYTHONPATH", root().join("tools/python"));
    c
}

#[test]
fn the_python_message_classes_are_the_ones_generated_from_lidas_schemas() {
    let out = python()
        .args(["-m", "lida_component.generate", "--lida"])
        .arg(common::exe())
        .output()
        .unwrap();
    let generated = ok(out, "lida-python-messages --lida lida");
    let committed =
        std::fs::read_to_string(root().join("tools/python/lida_component/messages.py")).unwrap();
    assert!(
        generated == committed,
        "tools/python/lida_component/messages.py is stale: rerun \
         `lida-python-messages --lida lida -o tools/python/lida_component/messages.py`"
    );
    for class in [
        "class Situation(Message)",
        "class Coalition(Message)",
        "class Stamp",
    ] {
        assert!(generated.contains(class), "{class}");
    }
}

#[test]
fn the_python_message_classes_decode_every_recorded_message_and_refuse_broken_ones() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("run.mcap");
    let mut run = lida();
    run.args([
        "run", "--seed", "2", "--trials", "1", "--steps", "40", "--record",
    ])
    .arg(&file);
    ok(run.output().unwrap(), "lida run --record");
    let out = python()
        .arg("tests/python/check_messages.py")
        .arg(&file)
        .output()
        .unwrap();
    let said: serde_json::Value = serde_json::from_str(&ok(out, "check_messages.py")).unwrap();
    let checked = said["checked"].as_object().unwrap();
    for port in [
        "csm/situation",
        "attention/coalition",
        "sms/output",
        "environment/frame",
    ] {
        let key = format!("lida/run-2/{port}");
        assert_eq!(checked[&key], 41, "{key}: every cycle's message decoded");
    }
    assert!(said["refused"].as_u64().unwrap() >= 300, "{said}");
}

#[test]
fn a_malformed_message_to_a_python_component_fails_a_lockstep_run_naming_port_sender_and_field() {
    let id = run_id("pygarbage");
    let endpoint = free_endpoint();
    let launch = lida()
        .args(["launch", "--graph", &python_graph(), "--run-id", &id])
        .args(["--listen", &endpoint, "--trials", "2", "--steps", "3000"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let situation = format!("lida/{id}/csm/situation");
    let stranger = python()
        .args([
            "tests/python/publish_garbage.py",
            &endpoint,
            &id,
            "attention",
            &situation,
        ])
        .output()
        .unwrap();
    ok(stranger, "publish_garbage.py");
    let out = launch.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "the launch must fail: {stderr}");
    assert!(
        stderr.contains("attention: cannot decode input `situation` from `csm`")
            && stderr.contains("field `body.structures`: missing"),
        "the component names the port, the sender and the field: {stderr}"
    );
    assert_no_orphans(&id);
}
