//! `lida report` on a results.sqlite built by hand (the schema `lida sweep` writes): its IQM
//! and probability of improvement equal values computed by hand, its files are all there, and
//! a database without runs is a clear error.

mod common;

use common::{lida, ok};
use rusqlite::Connection;
use std::path::Path;

use lida_report::synthetic::SCHEMA;

/// Cells: `dynamic` with box distances 1..8, `other` with 2,2,2,2,10,10,0,0, and three cells of
/// a θ axis.
fn database(dir: &Path) {
    let db = Connection::open(dir.join("results.sqlite")).unwrap();
    db.execute_batch(SCHEMA).unwrap();
    let file = "# A hand-made sweep.\n# Prediction: dynamic beats other.\nname = \"hand\"\n";
    for (key, value) in [
        ("file", file),
        ("path", "sweeps/hand.toml"),
        ("lida_version", "0.1.0"),
        ("git_revision", "0123abc"),
    ] {
        db.execute("INSERT INTO sweep VALUES (?1, ?2)", (key, value))
            .unwrap();
    }
    let theta = "agent:sms.learning_rate.params.theta";
    let cells: Vec<(&str, String, Vec<f64>)> = vec![
        ("dynamic", "{}".into(), (1..=8).map(f64::from).collect()),
        (
            "other",
            "{}".into(),
            vec![2.0, 2.0, 2.0, 2.0, 10.0, 10.0, 0.0, 0.0],
        ),
        (
            "theta=0",
            format!("{{\"{theta}\": 0.0}}"),
            vec![1.0, 1.5, 2.0],
        ),
        (
            "theta=0.01",
            format!("{{\"{theta}\": 0.01}}"),
            vec![2.0, 2.5, 3.0],
        ),
        (
            "theta=1",
            format!("{{\"{theta}\": 1.0}}"),
            vec![3.0, 3.5, 4.0],
        ),
    ];
    for (cell, (label, overrides, distances)) in cells.iter().enumerate() {
        db.execute(
            "INSERT INTO cells VALUES (?1, ?2, 'agent.toml', 'world.toml', ?3, 'h')",
            (cell as i64, label, overrides),
        )
        .unwrap();
        for (seed, d) in distances.iter().enumerate() {
            // One world's event, in the trial it took effect, as a run's report gives it.
            // And a regime switch in trial 1, from base to heavy at step 50.
            let trials = r#"[{"trial": 0, "metrics": {"regimes": [{"from_step": 0, "regime": "base"}]}}, {"trial": 1, "metrics": {"events": ["trial 1 step 0: box.*.mass = 4"], "regimes": [{"from_step": 0, "regime": "base"}, {"from_step": 50, "regime": "heavy"}]}}]"#;
            let metrics = format!(
                "{{\"tracked_reward_curve\": [0.1, 0.2, {}], \"trials\": {trials}}}",
                d / 10.0
            );
            db.execute(
                "INSERT INTO runs VALUES (?1, ?2, 2, 100, ?3, ?4, ?5, ?6, 0.1)",
                (cell as i64, seed as i64, d, d / 2.0, -d / 10.0, metrics),
            )
            .unwrap();
            for trial in 0..2 {
                let fsm = format!(
                    "{{\"pusher\": {{\"mean_beta\": {}, \"n\": 3, \"s\": 1, \"occupancy\": 0.5}}}}",
                    0.5 + 0.1 * f64::from(trial)
                );
                db.execute(
                    "INSERT INTO trials VALUES (?1, ?2, ?3, ?4, ?4, '{}', 0.0, ?5)",
                    (cell as i64, seed as i64, trial, d / 2.0, fsm),
                )
                .unwrap();
            }
        }
    }
}

#[test]
fn the_report_gives_hand_computed_iqm_and_probability_of_improvement() {
    let dir = tempfile::tempdir().unwrap();
    database(dir.path());
    let out = lida()
        .args([
            "report",
            dir.path().to_str().unwrap(),
            "--resamples",
            "2000",
        ])
        .output()
        .unwrap();
    let said = ok(out, "lida report");
    assert!(said.contains("5 cells, 25 runs"), "{said}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("report.json")).unwrap())
            .unwrap();
    let dynamic = &json["cells"][0]["metrics"]["box_distance_m"];
    // IQM of 1..8: drop ⌊8/4⌋ = 2 at each end, mean(3, 4, 5, 6) = 4.5.
    assert_eq!(dynamic["iqm"]["point"], 4.5);
    assert_eq!(dynamic["mean"]["point"], 4.5);
    let ci = &dynamic["iqm"]["ci"];
    assert!(ci["low"].as_f64().unwrap() < 4.5 && ci["high"].as_f64().unwrap() > 4.5);
    // P(dynamic > other) over 8 × 8 pairs: each y = 2 (×4) is beaten by 3..8 (6) and tied by
    // 2 (½): 6.5 × 4 = 26; y = 10 (×2): 0; y = 0 (×2): 8 × 2 = 16. (26 + 16) / 64 = 0.65625.
    let pair = &json["pairs"][0];
    assert_eq!(
        (pair["x"].as_str(), pair["y"].as_str()),
        (Some("dynamic"), Some("other"))
    );
    assert_eq!(pair["improvement"]["point"], 0.65625);
    assert!(pair["holm_p"].as_f64().unwrap() >= pair["welch"]["p_value"].as_f64().unwrap());
    assert!(json["paper"].is_null(), "no paper conditions here");
    // Each run's pusher β: trials at 0.5 and 0.6, so 0.55 in every run.
    let beta = &json["cells"][0]["beta"]["pusher"]["point"];
    assert!((beta.as_f64().unwrap() - 0.55).abs() < 1e-12, "{beta}");
    let md = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
    assert!(md.contains("| dynamic | 8 | 4.5000 ["), "{md}");
    // It starts with what was run (at a58068f it never said).
    assert!(
        md.starts_with("# Sweep report\n\n## What was run\n"),
        "{md}"
    );
    for line in [
        "- sweep: **hand** (`sweeps/hand.toml`)",
        "- run by lida 0.1.0, git revision 0123abc",
        "- 2 trials × 100 steps",
        "- seeds: 0–7 (8 seeds)",
        "- agents: agent.toml",
        "- world world.toml",
        "  - event in trial 1: trial 1 step 0: box.*.mass = 4",
        "> Prediction: dynamic beats other.",
    ] {
        assert!(md.contains(line), "{line} in {md}");
    }
    for figure in [
        "learning_curves",
        "figure5_iqm",
        "beta_pusher",
        "profile_box_distance",
        "axis_agent_sms_learning_rate_params_theta",
    ] {
        for ext in ["png", "svg"] {
            let file = dir.path().join("figures").join(format!("{figure}.{ext}"));
            assert!(
                std::fs::metadata(&file).is_ok_and(|m| m.len() > 1000),
                "{file:?}"
            );
        }
        assert!(
            md.contains(&format!("figures/{figure}.png")),
            "{figure} in report.md"
        );
    }
}

/// The texts of an SVG figure: each `<text ...>` element's attributes and content.
fn svg_texts(svg: &str) -> Vec<(String, String)> {
    svg.split("<text")
        .skip(1)
        .filter_map(|t| {
            let (attributes, rest) = t.split_once('>')?;
            let (content, _) = rest.split_once("</text>")?;
            Some((attributes.to_owned(), content.trim().to_owned()))
        })
        .collect()
}

/// At a58068f a 2-trial figure had ticks at trial 1.1, 1.2, ..., labels such as
/// `1.7999999999999998`, trials counted from 1 and nothing marked; now its trial axis has a
/// tick per trial from 0, every label is rounded, and the event and the regime switch of
/// trial 1 are marked.
#[test]
fn per_trial_figures_tick_whole_trials_round_their_labels_and_mark_events_and_regime_switches() {
    let dir = tempfile::tempdir().unwrap();
    database(dir.path());
    let out = lida()
        .args(["report", dir.path().to_str().unwrap(), "--resamples", "200"])
        .output()
        .unwrap();
    ok(out, "lida report");
    for figure in ["learning_curves", "beta_pusher"] {
        let file = dir.path().join("figures").join(format!("{figure}.svg"));
        let texts = svg_texts(&std::fs::read_to_string(&file).unwrap());
        let numbers: Vec<&(String, String)> = texts
            .iter()
            .filter(|(_, t)| t.parse::<f64>().is_ok())
            .collect();
        for (_, label) in &numbers {
            let decimals = label.split_once('.').map_or(0, |(_, d)| d.len());
            assert!(decimals <= 4, "{figure}: tick label {label} is not rounded");
        }
        // The x axis's labels are centred under their ticks, the y axis's right-aligned.
        let x_ticks: Vec<&str> = numbers
            .iter()
            .filter(|(a, _)| a.contains("text-anchor=\"middle\""))
            .map(|(_, t)| t.as_str())
            .collect();
        assert_eq!(x_ticks, ["0", "1"], "{figure}: one tick per trial, from 0");
        let words: Vec<&str> = texts.iter().map(|(_, t)| t.as_str()).collect();
        assert!(
            words.contains(&"event"),
            "{figure}: the event is marked: {words:?}"
        );
        assert!(
            words.contains(&"regime switch"),
            "{figure}: the regime switch is marked: {words:?}"
        );
    }
}

#[test]
fn a_database_without_runs_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    Connection::open(dir.path().join("results.sqlite"))
        .unwrap()
        .execute_batch(SCHEMA)
        .unwrap();
    let out = lida()
        .args(["report", dir.path().to_str().unwrap()])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("no runs yet"), "{stderr}");
    let missing = lida()
        .args(["report", "/nonexistent-dir"])
        .output()
        .unwrap();
    // An unreadable input exits 2, as a bad config does (1 at a58068f).
    assert_eq!(missing.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("results.sqlite"));
}

/// A trace line of FSM `fsm`, entry (`state`, forward), error `delta`.
fn trace_line(fsm: &str, state: u64, delta: f64) -> String {
    format!(
        "{{\"trial\":0,\"step\":1,\"fsm\":\"{fsm}\",\"state\":{state},\"command\":\"forward\",\
         \"reward\":0.0,\"delta\":{delta},\"beta\":0.5,\"n\":0,\"s\":0}}"
    )
}

#[test]
fn the_sign_measures_of_traces_are_the_hand_computed_ones() {
    let dir = tempfile::tempdir().unwrap();
    let group = dir.path().join("traces").join("g");
    std::fs::create_dir_all(&group).unwrap();
    // Run 1, pusher: signs + + − + (states 0 0 1 0): pooled pairs ++ +− −+: P(same) = 1/3;
    // entry 0: + + +: 2 of 2 same; entry 1: one error, no pair. t: 1 2 1 0: drift 0/4 = 0.
    // Run 2, pusher: + + + +, all state 0: P(same) = 1 pooled and in the entry; drift 4/4 = 1.
    let runs = [
        vec![(0, 1.0), (0, 2.0), (1, -1.0), (0, 0.5)],
        vec![(0, 1.0), (0, 1.0), (0, 1.0), (0, 1.0)],
    ];
    for (i, run) in runs.iter().enumerate() {
        let text: Vec<String> = run
            .iter()
            .map(|(s, d)| trace_line("pusher", *s, *d))
            .collect();
        std::fs::write(group.join(format!("seed_{i}.jsonl")), text.join("\n")).unwrap();
    }
    let out = lida()
        .args(["report", dir.path().to_str().unwrap(), "--resamples", "500"])
        .output()
        .unwrap();
    let said = ok(out, "lida report");
    assert!(said.contains("1 groups of traces"), "{said}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("signs.json")).unwrap())
            .unwrap();
    let pusher = &json["g"]["pusher"];
    let point = |k: &str| pusher[k]["point"].as_f64().unwrap();
    assert!((point("p_same_pooled") - (1.0 / 3.0 + 1.0) / 2.0).abs() < 1e-12);
    assert_eq!(point("p_same_entry"), 1.0);
    assert_eq!(point("drift"), 0.5);
    assert!(
        pusher["r1_entry"].is_null(),
        "constant signs have no correlation"
    );
    for figure in ["signs_lags_g", "signs_t_g"] {
        let file = dir.path().join("figures").join(format!("{figure}.png"));
        assert!(
            std::fs::metadata(&file).is_ok_and(|m| m.len() > 1000),
            "{file:?}"
        );
    }
    // A line that is not a trace line is named with its file and line.
    std::fs::write(group.join("seed_9.jsonl"), "{\"fsm\": 1}\n").unwrap();
    let out = lida()
        .args(["report", dir.path().to_str().unwrap()])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("seed_9.jsonl:1"), "{stderr}");
}

#[test]
fn free_run_launches_get_a_table_of_steps_missed() {
    let dir = tempfile::tempdir().unwrap();
    let db = Connection::open(dir.path().join("results.sqlite")).unwrap();
    db.execute_batch(SCHEMA).unwrap();
    db.execute(
        "INSERT INTO cells VALUES (0, 'dynamic 1x', 'a.toml', 'w.toml', '{}', 'h')",
        (),
    )
    .unwrap();
    for (seed, missed) in [(0, 2), (1, 4)] {
        let metrics =
            format!("{{\"free_run\": {{\"sms\": {{\"processed\": 98, \"missed\": {missed}}}}}}}");
        db.execute(
            "INSERT INTO runs VALUES (0, ?1, 1, 100, 1.0, 1.0, 0.0, ?2, 0.1)",
            (seed, metrics),
        )
        .unwrap();
    }
    drop(db);
    let out = lida()
        .args(["report", dir.path().to_str().unwrap(), "--resamples", "500"])
        .output()
        .unwrap();
    ok(out, "lida report");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("report.json")).unwrap())
            .unwrap();
    assert_eq!(json["cells"][0]["missed"]["sms"]["point"], 3.0);
    let md = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
    assert!(md.contains("## Steps missed per component"), "{md}");
    assert!(md.contains("| dynamic 1x | 3.0000 ["), "{md}");
}

#[test]
fn cells_where_no_box_moves_are_reported_not_refused() {
    // A world where nothing moves gives 0 m in every run: Welch's t is 0/0 there, and the
    // report says p = 1 instead of failing.
    let dir = tempfile::tempdir().unwrap();
    let db = Connection::open(dir.path().join("results.sqlite")).unwrap();
    db.execute_batch(SCHEMA).unwrap();
    for cell in 0..2 {
        db.execute(
            "INSERT INTO cells VALUES (?1, ?2, 'a.toml', 'w.toml', '{}', 'h')",
            (cell, format!("still_{cell}")),
        )
        .unwrap();
        for seed in 0..3 {
            db.execute(
                "INSERT INTO runs VALUES (?1, ?2, 1, 100, 0.0, 0.0, 0.0, '{}', 0.1)",
                (cell, seed),
            )
            .unwrap();
        }
    }
    drop(db);
    let out = lida()
        .args(["report", dir.path().to_str().unwrap(), "--resamples", "200"])
        .output()
        .unwrap();
    ok(out, "lida report");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("report.json")).unwrap())
            .unwrap();
    let pair = &json["pairs"][0];
    assert_eq!(pair["welch"]["p_value"], 1.0);
    assert_eq!(pair["improvement"]["point"], 0.5);
}
