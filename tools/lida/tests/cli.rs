//! The `lida` binary end to end: `lida experiment` writes every output file and is
//! deterministic, `lida run --trace` writes the reward-update trace, bad input exits 2 with
//! an error naming file, line and field.

mod common;

use common::root;
use std::path::Path;
use std::process::Output;

fn lida(args: &[&str]) -> Output {
    common::lida()
        .env_remove("RUST_LOG")
        .args(args)
        .output()
        .expect("lida runs")
}

fn ok(args: &[&str]) -> String {
    let out = lida(args);
    assert!(
        out.status.success(),
        "lida {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn experiment(out: &Path) -> String {
    ok(&[
        "experiment",
        "--seeds",
        "3",
        "--trials",
        "2",
        "--steps",
        "100",
        "--out",
        out.to_str().unwrap(),
    ])
}

#[test]
fn experiment_writes_every_output_and_is_deterministic() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let table = experiment(&a);
    for (condition, _) in lida_experiment::PAPER_TABLE1 {
        assert!(
            table.contains(condition),
            "the table lists {condition}:\n{table}"
        );
    }
    assert!(
        table.contains("1.6002"),
        "the paper's value stands beside ours:\n{table}"
    );
    let runs = std::fs::read_to_string(a.join("runs.csv")).unwrap();
    assert_eq!(runs.lines().count(), 1 + 6 * 3, "{runs}");
    assert!(
        runs.starts_with("condition,seed,total_box_distance_m"),
        "{runs}"
    );
    let table_csv = std::fs::read_to_string(a.join("table1.csv")).unwrap();
    assert_eq!(table_csv.lines().count(), 1 + 6);
    assert!(
        std::fs::read_to_string(a.join("table1.md"))
            .unwrap()
            .contains("| dynamic")
    );
    let png = std::fs::read(a.join("figure5.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let svg = std::fs::read_to_string(a.join("figure5.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("constant_0.9"));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["protocol"]["trials"], 2);
    let conditions = summary["conditions"].as_array().unwrap();
    assert_eq!(conditions.len(), 6);
    for c in conditions {
        assert_eq!(c["seeds"], 3);
        let mean = c["box_distance_m"]["mean"].as_f64().unwrap();
        let [lo, hi] = [0, 1].map(|i| c["box_distance_m"]["ci95"][i].as_f64().unwrap());
        assert!(lo <= mean && mean <= hi, "{c}");
        assert!(c["pusher_avg_reward_final"]["mean"].as_f64().is_some());
    }
    // 2 × 100 steps sampled every 50: 4 points per run; the figure has them all.
    experiment(&b);
    for file in ["runs.csv", "table1.csv", "summary.json"] {
        let (x, y) = (
            std::fs::read(a.join(file)).unwrap(),
            std::fs::read(b.join(file)).unwrap(),
        );
        assert!(
            x == y,
            "{file} differs between two runs with the same seeds"
        );
    }
}

#[test]
fn run_writes_a_trace_of_every_update() {
    let dir = tempfile::tempdir().unwrap();
    let trace = dir.path().join("t.jsonl");
    let args = [
        "run",
        "--agent",
        "agent_configs/dynamic.toml",
        "--seed",
        "4",
        "--trials",
        "2",
        "--steps",
        "60",
        "--trace",
        trace.to_str().unwrap(),
    ];
    let printed = ok(&args);
    assert!(printed.contains("pusher avg reward"), "{printed}");
    let first = std::fs::read_to_string(&trace).unwrap();
    assert_eq!(first.lines().count(), 120, "one update per command");
    let fields = [
        "trial",
        "step",
        "fsm",
        "state",
        "command",
        "reward",
        "next_state",
        "q_before",
        "max_next_q",
        "delta",
        "beta",
        "n",
        "s",
        "q_after",
        "policy",
        "visits",
    ];
    for line in first.lines() {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        for f in fields {
            assert!(v.get(f).is_some(), "{f} missing in {line}");
        }
        assert!(
            v.get("regime").is_none(),
            "no regime in a world without: {line}"
        );
    }
    ok(&args);
    assert_eq!(
        std::fs::read_to_string(&trace).unwrap(),
        first,
        "same seed, same trace"
    );
}

#[test]
fn bad_configs_exit_2_naming_file_line_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    let base = root().join("agent_configs/dynamic.toml");
    std::fs::write(
        &bad,
        format!(
            "extends = {:?}\nname = \"x\"\n[sms.fsm.pusher]\ntrigger = \"bumper\"\n",
            base.to_str().unwrap()
        ),
    )
    .unwrap();
    let out = lida(&["run", "--agent", bad.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.toml:4:"), "{err}");
    assert!(
        err.contains("sms.fsm.pusher.trigger") && err.contains("bump"),
        "{err}"
    );
    let out = lida(&[
        "experiment",
        "--seeds",
        "1",
        "--world",
        "no/such/world.toml",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no/such/world.toml"));
}

#[test]
fn policies_lists_every_builtin_with_its_params_and_scope() {
    let text = ok(&["policies"]);
    for name in [
        "constant",
        "dynamic",
        "visit_count",
        "kalman",
        "pearce_hall",
        "delta_bar_delta",
        "idbd",
        "herzfeld",
        "autostep",
        "autostep_per_weight",
        "alpha_bound",
        "consistency",
        "script",
        "remote",
    ] {
        assert!(
            text.contains(&format!("{name}\n")),
            "{name} missing:\n{text}"
        );
    }
    assert!(text.contains("params.decay (default 1; (0, 1]"), "{text}");
    assert!(text.contains("Even-Dar & Mansour"), "{text}");
    let json: serde_json::Value = serde_json::from_str(&ok(&["policies", "--json"])).unwrap();
    let all = json.as_array().unwrap();
    assert_eq!(all.len(), 14);
    // Autostep as Mahmood et al. 2012 publish it; the per-weight normaliser under its own name.
    let about = |name: &str| {
        all.iter()
            .find(|p| p["name"] == name)
            .map(|p| p.to_string())
            .unwrap_or_default()
    };
    assert!(
        about("autostep").contains("Mahmood") && !about("autostep").contains("variant"),
        "{}",
        about("autostep")
    );
    assert!(
        about("autostep_per_weight").contains("not the published algorithm"),
        "{}",
        about("autostep_per_weight")
    );
    let scoped: Vec<&str> = all
        .iter()
        .filter(|p| !p["scopes"].as_array().unwrap().is_empty())
        .map(|p| p["name"].as_str().unwrap())
        .collect();
    assert_eq!(scoped, ["dynamic", "herzfeld", "script"]);
    let kalman = all.iter().find(|p| p["name"] == "kalman").unwrap();
    assert_eq!(kalman["params"][0]["name"], "q");
    assert_eq!(kalman["params"][0]["default"], 0.01);
}
