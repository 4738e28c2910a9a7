//! Graphs in sweeps (issue 28, item 5): a sweep of two graphs × 5 seeds, the graph an axis,
//! runs each cell on its graph (a cell's run is `lida run --graph`'s, bit for bit) and
//! `lida report` shows, per cell, each codelet's share of the broadcasts that cued updates.

mod common;

use common::results::rows;
use common::{lida, ok};
use rusqlite::types::Value;
use std::path::Path;

const STEPS: &str = "80";

/// The sweep file: the dynamic agent on the paper's graph and on two_codelets, 5 seeds.
fn graph_sweep(dir: &Path) -> std::path::PathBuf {
    let text = format!(
        "# Prediction: the focused codelet wins only a small share of the cued updates.\n\
         name = \"graphs\"\n\
         agents = [\"agent_configs/dynamic.toml\"]\n\
         worlds = [\"world_configs/paper_arena.toml\"]\n\
         seeds = {{ from = 0, count = 5 }}\n\
         trials = 2\n\
         steps = {STEPS}\n\
         [[axis]]\n\
         path = \"graph\"\n\
         values = [\"lida_cycle\", \"two_codelets\"]\n"
    );
    let file = dir.join("graphs.toml");
    std::fs::write(&file, text).unwrap();
    file
}

/// `lida run --json` of the dynamic agent on `graph` with `seed`.
fn run_json(graph: &str, seed: u64) -> serde_json::Value {
    let out = lida()
        .args(["run", "--agent", "agent_configs/dynamic.toml", "--graph"])
        .arg(format!("agent_configs/graphs/{graph}.toml"))
        .args([
            "--seed",
            &seed.to_string(),
            "--trials",
            "2",
            "--steps",
            STEPS,
        ])
        .arg("--json")
        .output()
        .unwrap();
    serde_json::from_str(&ok(out, "lida run --json")).unwrap()
}

fn int(v: &Value) -> i64 {
    match v {
        Value::Integer(n) => *n,
        other => panic!("not an integer: {other:?}"),
    }
}

#[test]
fn a_sweep_of_two_graphs_over_five_seeds_runs_each_graph_and_reports_codelet_shares() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("out");
    let out = lida()
        .arg("sweep")
        .arg(graph_sweep(dir.path()))
        .arg("--out")
        .arg(&out_dir)
        .output()
        .unwrap();
    let table = ok(out, "lida sweep");
    assert!(
        table.contains("dynamic graph=lida_cycle") && table.contains("dynamic graph=two_codelets"),
        "{table}"
    );
    let db = out_dir.join("results.sqlite");
    let runs = rows(
        &db,
        "SELECT label, seed, metrics FROM runs JOIN cells USING (cell) ORDER BY cell, seed",
    );
    assert_eq!(runs.len(), 2 * 5, "two graphs × 5 seeds");
    // Each run is its graph's: the report `lida run --graph` gives for the seed.
    for row in &runs {
        let (Value::Text(label), Value::Text(metrics)) = (&row[0], &row[2]) else {
            panic!("label and metrics are text")
        };
        let seed = int(&row[1]).unsigned_abs();
        let graph = label.rsplit('=').next().unwrap();
        let swept: serde_json::Value = serde_json::from_str(metrics).unwrap();
        let direct = run_json(graph, seed);
        assert_eq!(swept["trials"], direct["trials"], "{label} seed {seed}");
        assert_eq!(swept["codelet_wins"], direct["codelet_wins"], "{label}");
    }
    // The codelets table: per run of two_codelets, both codelets, their cued updates adding
    // up to the run's reward updates; none for the paper's one codelet.
    let cued = rows(
        &db,
        "SELECT label, seed, codelet, SUM(updates) FROM codelets JOIN cells USING (cell) \
         GROUP BY cell, seed, codelet ORDER BY cell, seed, codelet",
    );
    assert_eq!(cued.len(), 5 * 2, "5 runs × 2 codelets: {cued:?}");
    let mut total = 0;
    for pair in cued.chunks(2) {
        assert_eq!(pair[0][0], Value::Text("dynamic graph=two_codelets".into()));
        let seed = int(&pair[0][1]).unsigned_abs();
        let direct = run_json("two_codelets", seed);
        let updates = direct["reward_updates"].as_i64().unwrap();
        assert_eq!(int(&pair[0][3]) + int(&pair[1][3]), updates, "seed {seed}");
        total += updates;
    }
    let out = lida().arg("report").arg(&out_dir).output().unwrap();
    ok(out, "lida report");
    let md = std::fs::read_to_string(out_dir.join("report.md")).unwrap();
    assert!(md.contains("Few seeds: 5 runs"), "{md}");
    assert!(
        md.contains("## Codelets: whose broadcasts cued the updates"),
        "{md}"
    );
    let shares: Vec<(&str, i64, f64)> = md
        .lines()
        .filter(|l| l.starts_with("| dynamic graph=two_codelets | "))
        .map(|l| l.split('|').map(str::trim).collect::<Vec<&str>>())
        .filter(|cols| cols[2].ends_with("attention"))
        .map(|cols| {
            let share = cols[4].split(' ').next().unwrap().parse().unwrap();
            (cols[2], cols[3].parse().unwrap(), share)
        })
        .collect();
    assert_eq!(shares.len(), 2, "{md}");
    assert_eq!(shares[0].0, "attention");
    assert_eq!(shares[1].0, "stuck_attention");
    assert_eq!(shares[0].1 + shares[1].1, total, "the cued updates, summed");
    let sum = shares[0].2 + shares[1].2;
    assert!((sum - 1.0).abs() < 2e-4, "the shares add up to 1: {sum}");
    assert!(
        !md.contains("| dynamic graph=lida_cycle | attention |"),
        "the paper's one codelet has no share to report"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("report.json")).unwrap())
            .unwrap();
    assert_eq!(
        json["cells"][1]["codelets"]["attention"]["updates"]
            .as_i64()
            .unwrap(),
        shares[0].1
    );
}
