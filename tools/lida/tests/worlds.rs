//! Worlds that change during a run, through the `lida` binary: a regime run's trace says the
//! regime of every step, as its report does; a launched run of a changing world (events,
//! regimes, bit flips, reward noise) is bit-identical to `lida run`; a bad path or value in
//! `set` exits 2 naming file, line, the path and what was meant.

mod common;

use common::{lida, ok, root, run_id};
use serde_json::Value;
use std::path::Path;

fn json(s: &str) -> Value {
    serde_json::from_str(s).unwrap()
}

/// The regime in force at `step`, from a trial report's spans.
fn regime_at(spans: &[Value], step: u64) -> &str {
    spans
        .iter()
        .rev()
        .find(|s| s["from_step"].as_u64().unwrap() <= step)
        .and_then(|s| s["regime"].as_str())
        .unwrap()
}

#[test]
fn a_regime_runs_trace_shows_the_regime_of_every_step_as_its_report_does() {
    let dir = tempfile::tempdir().unwrap();
    let trace = dir.path().join("t.jsonl");
    let out = lida()
        .args(["run", "--world", "world_configs/switching_mirror.toml"])
        .args(["--seed", "1", "--trials", "4", "--steps", "500", "--json"])
        .args(["--trace", trace.to_str().unwrap()])
        .output()
        .unwrap();
    let report = json(&ok(out, "lida run"));
    let text = std::fs::read_to_string(&trace).unwrap();
    let lines: Vec<Value> = text.lines().map(json).collect();
    assert_eq!(lines.len(), 4 * 500, "one update per step of this run");
    let mut switches = 0;
    for (i, line) in lines.iter().enumerate() {
        let (trial, step) = (
            line["trial"].as_u64().unwrap(),
            line["step"].as_u64().unwrap(),
        );
        assert_eq!(
            (trial, step),
            (i as u64 / 500, i as u64 % 500),
            "every step, in order"
        );
        let regime = line["regime"].as_str().expect("a regime on every line");
        let spans = report["trials"][trial as usize]["metrics"]["regimes"]
            .as_array()
            .unwrap();
        assert_eq!(regime, regime_at(spans, step), "trial {trial} step {step}");
        if step == 0 {
            assert_eq!(regime, "base", "each trial starts in base");
        } else if step % 50 != 0 {
            assert_eq!(regime, lines[i - 1]["regime"], "no switch inside a block");
        }
        if step > 0 && regime != lines[i - 1]["regime"] {
            switches += 1;
        }
    }
    assert!(switches >= 2, "seed 1 switches ({switches} times)");
    for trial in report["trials"].as_array().unwrap() {
        let by_name = &trial["metrics"]["box_distance_by_name_m"];
        let sum: f64 = ["box_left", "box_middle", "box_right"]
            .iter()
            .map(|b| by_name[b].as_f64().unwrap())
            .sum();
        let total = trial["metrics"]["box_distance_m"].as_f64().unwrap();
        assert!((sum - total).abs() < 1e-12, "{by_name} sums to {total}");
    }
}

/// A world with every kind of change and an agent with both new options, in `dir`.
fn changing_configs(dir: &Path) -> (String, String) {
    let world = dir.join("world.toml");
    let paper = root().join("world_configs/paper_arena.toml");
    std::fs::write(
        &world,
        format!(
            "extends = {paper:?}\n\
             [robot.sensing]\nflip_probability = 0.02\n\
             [[event]]\nat = {{ trial = 0, step = 30 }}\nset = {{ \"box.box_middle.mass\" = 0.5, \"arena.wall_friction\" = 0.1 }}\n\
             [[event]]\nat = {{ trial = 1 }}\nset = {{ \"robot.sensor.front_r2.enabled\" = false }}\n\
             [[regime]]\nname = \"mirror\"\nblock_steps = 10\nstay_probability = 0.7\n\
             set = {{ \"robot.turn_gain\" = -1, \"robot.forward_speed\" = 0.05 }}\n"
        ),
    )
    .unwrap();
    let agent = dir.join("agent.toml");
    let dynamic = root().join("agent_configs/dynamic.toml");
    std::fs::write(
        &agent,
        format!(
            "extends = {dynamic:?}\nname = \"noisy\"\n[sms]\ntie_break = \"first\"\n\
             [sms.fsm.pusher.rewards]\ndefault = 0.0\nnoise_sd = 0.3\n"
        ),
    )
    .unwrap();
    let s = |p: &Path| p.to_str().unwrap().to_owned();
    (s(&agent), s(&world))
}

#[test]
fn a_launched_changing_world_is_bit_identical_to_run() {
    let dir = tempfile::tempdir().unwrap();
    let (agent, world) = changing_configs(dir.path());
    let protocol = ["--seed", "5", "--trials", "2", "--steps", "60", "--json"];
    let run = |command: &str, trace: &str, extra: &[&str]| {
        let trace = dir.path().join(trace);
        let out = lida()
            .args([command, "--agent", &agent, "--world", &world])
            .args(protocol)
            .args(["--trace", trace.to_str().unwrap()])
            .args(extra)
            .output()
            .unwrap();
        let report = json(&ok(out, command));
        (report, std::fs::read(trace).unwrap())
    };
    let (expected, expected_trace) = run("run", "run.jsonl", &[]);
    let (launched, launched_trace) = run("launch", "launch.jsonl", &["--run-id", &run_id("w")]);
    assert_eq!(launched, expected, "the same report in both placements");
    assert!(!expected_trace.is_empty() && launched_trace == expected_trace);
    // The changes did change the run: the noise makes rewards other than the schedule's.
    let text = String::from_utf8(expected_trace).unwrap();
    assert!(
        text.contains("\"regime\":\"mirror\""),
        "the regime switched on"
    );
    let noisy = text.lines().map(json).any(|l| {
        let r = l["reward"].as_f64().unwrap();
        l["fsm"] == "pusher" && r.fract() != 0.0
    });
    assert!(noisy, "the pusher's rewards carry noise");
}

/// `lida run` of a world `extends`-ing the paper's with `tail`: stderr, after checking the
/// exit code is 2 and the message names the file and `line`.
fn bad_world(tail: &str, line: usize) -> String {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("bad.toml");
    let paper = root().join("world_configs/paper_arena.toml");
    std::fs::write(&file, format!("extends = {paper:?}\n{tail}")).unwrap();
    let out = lida()
        .args(["run", "--world", file.to_str().unwrap(), "--steps", "5"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains(&format!("bad.toml:{line}:")), "{err}");
    err
}

#[test]
fn a_bad_path_or_value_exits_2_with_file_line_path_and_did_you_mean() {
    let err = bad_world(
        "[[event]]\nat = { trial = 4 }\nset = { \"box.*.mas\" = 1000 }\n",
        4,
    );
    assert!(err.contains("event[0].set.\"box.*.mas\""), "{err}");
    assert!(err.contains("unknown world path `box.*.mas`"), "{err}");
    assert!(err.contains("did you mean `box.*.mass`?"), "{err}");
    let err = bad_world(
        "[[regime]]\nname = \"m\"\nblock_steps = 50\nstay_probability = 0.9\n\
         set = { \"robot.turn_gain\" = -1,\n  \"robot.sensor.*.enabled\" = 0 }\n",
        7,
    );
    assert!(
        err.contains("regime[0].set.\"robot.sensor.*.enabled\""),
        "{err}"
    );
    assert!(
        err.contains("takes true or false, got the number 0"),
        "{err}"
    );
    assert!(
        err.contains("did you mean `\"robot.sensor.*.enabled\" = false`?"),
        "{err}"
    );
    let err = bad_world(
        "[[event]]\nat = { trial = 1 }\nset = { \"box.box_left.mass\" = \"heavy\" }\n",
        4,
    );
    assert!(
        err.contains("did you mean `\"box.box_left.mass\" = 0.1`?"),
        "{err}"
    );
    let err = bad_world("[robot]\nturn_gian = -1\n", 3);
    assert!(err.contains("did you mean `turn_gain`?"), "{err}");
}
