//! `lida lab` end to end: a small task file runs both phases into results.sqlite (the sweep's
//! tables, `kind = lab`), `lida report` makes its tables and figures from that database alone,
//! a second `lida lab` adds nothing, and a misspelt key exits 2 naming its line.

mod common;

use common::{lida, ok};
use rusqlite::Connection;

const TASK: &str = r#"# a shortened bandit
name = "tiny_bandit"
budget = 2
tune_seeds = [0, 1]
eval_seeds = [30, 31]

[task]
kind = "bandit"
steps = 500
bins = 5

[[policy]]
label = "sample_average"
policy = "visit_count"
params = { beta0 = 1.0, omega = 1.0 }

[[policy]]
policy = "constant"
grid.beta = [0.1, 0.5]

[[policy]]
policy = "autostep"
grid.mu = { log = [0.001, 0.1] }
"#;

#[test]
fn lab_runs_both_phases_and_report_reads_them() {
    let dir = tempfile::tempdir().unwrap();
    let task = dir.path().join("tiny.toml");
    std::fs::write(&task, TASK).unwrap();
    let out = dir.path().join("out");
    let run = |what| {
        let o = lida()
            .arg("lab")
            .arg(&task)
            .arg("--out")
            .arg(&out)
            .args(["--jobs", "2"])
            .output()
            .unwrap();
        ok(o, what)
    };
    run("lida lab");
    let db = Connection::open(out.join("results.sqlite")).unwrap();
    let kind: String = db
        .query_row("SELECT value FROM sweep WHERE key = 'kind'", [], |r| {
            r.get(0)
        })
        .unwrap();
    assert_eq!(kind, "lab");
    let count = |sql: &str| -> i64 { db.query_row(sql, [], |r| r.get(0)).unwrap() };
    // 1 + 2 + 2 cells × 2 tuning seeds, then 3 chosen cells × 2 held-out seeds.
    assert_eq!(count("SELECT COUNT(*) FROM cells"), 5);
    assert_eq!(count("SELECT COUNT(*) FROM runs WHERE seed < 30"), 10);
    assert_eq!(count("SELECT COUNT(*) FROM runs WHERE seed >= 30"), 6);
    run("lida lab again");
    assert_eq!(
        count("SELECT COUNT(*) FROM runs"),
        16,
        "a second run adds nothing"
    );
    let said = ok(
        lida().arg("report").arg(&out).output().unwrap(),
        "lida report",
    );
    assert!(
        said.contains("lab `tiny_bandit`: 3 rows × 1 conditions"),
        "{said}"
    );
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("## Held-out avg_reward: mean [95% CI]"), "{md}");
    assert!(
        md.contains("| sample_average |") && md.contains("| constant |"),
        "{md}"
    );
    assert!(md.contains("## Held-out optimal"), "{md}");
    for name in ["sensitivity", "beta", "profile"] {
        let png = format!("{name}_epsilon_0_1.png");
        assert!(out.join("figures").join(&png).exists(), "{png}: {md}");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(json["rows"].as_array().unwrap().len(), 3);
}

#[test]
fn a_misspelt_key_exits_2_naming_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let task = dir.path().join("bad.toml");
    std::fs::write(&task, TASK.replace("steps = 500", "stepz = 500")).unwrap();
    let o = lida().arg("lab").arg(&task).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let said = String::from_utf8_lossy(&o.stderr);
    assert!(
        said.contains("stepz") && said.contains("bad.toml:"),
        "{said}"
    );
}
