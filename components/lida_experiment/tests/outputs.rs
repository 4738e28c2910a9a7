//! End-to-end tests of `write_outputs` through the public API: every file is
//! written with the expected shape, summary.json round-trips, and identical
//! input gives byte-identical files.

use lida_experiment::{
    ConditionResult, ExperimentError, OUTPUT_FILES, Protocol, RunRecord, Summary, render_table,
    write_outputs,
};
use std::path::Path;

/// The paper's protocol shrunk: 3 trials × 20 steps sampled every 5 steps.
fn protocol() -> Protocol {
    Protocol {
        world: "worlds/box_pushing.toml".into(),
        trials: 3,
        steps_per_trial: 20,
        seeds: 4,
        first_seed: 1,
        sample_every: 5,
        gamma: Some(0.8),
        epsilon: Some(0.1),
    }
}

fn run(condition: &str, seed: u64, skill: f64) -> RunRecord {
    let s = seed as f64;
    let points = 12;
    RunRecord {
        condition: condition.into(),
        seed,
        trial_box_distance_m: (0..3)
            .map(|t| skill * 0.1 + 0.003 * s + 0.01 * t as f64)
            .collect(),
        trial_box_displacement_m: (0..3)
            .map(|t| skill * 0.05 + 0.001 * (s + t as f64))
            .collect(),
        pusher_reward_curve: (0..points)
            .map(|i| skill * (i as f64 + 1.0) / points as f64 + 0.01 * s)
            .collect(),
        pusher_reward_sum: 60.0 * skill + s,
        steps_run: 60,
        reward_updates: 100 + seed,
        broadcasts: 59,
    }
}

fn conditions() -> Vec<ConditionResult> {
    [("dynamic", 1.0), ("random", 0.2), ("constant_0.3", 0.5)]
        .into_iter()
        .map(|(name, skill)| ConditionResult {
            name: name.into(),
            runs: (1..=4).map(|seed| run(name, seed, skill)).collect(),
        })
        .collect()
}

fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn csv_rows(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(path).expect("readable csv");
    let header = r
        .headers()
        .expect("header")
        .iter()
        .map(String::from)
        .collect();
    let rows = r
        .records()
        .map(|rec| rec.expect("record").iter().map(String::from).collect())
        .collect();
    (header, rows)
}

#[test]
fn writes_all_six_files() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = tmp.path().join("nested/out");
    let summary = write_outputs(&dir, &protocol(), &conditions()).expect("valid input");
    for name in OUTPUT_FILES {
        let meta = std::fs::metadata(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(meta.len() > 0, "{name} is empty");
    }
    let names: Vec<&str> = summary.conditions.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ["dynamic", "random", "constant_0.3"]);

    // PNG: magic bytes, then IHDR with width and height.
    let png = read(&dir.join("figure5.png"));
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    assert_eq!(&png[12..16], b"IHDR");
    let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
    assert_eq!((be(&png[16..20]), be(&png[20..24])), (1000, 600));

    // SVG: an <svg element naming every condition and the title.
    let svg = String::from_utf8(read(&dir.join("figure5.svg"))).expect("utf-8 svg");
    assert!(svg.contains("<svg"));
    for name in names {
        assert!(svg.contains(name), "figure5.svg lacks {name}");
    }
    assert!(svg.contains("paper Fig. 5"));

    // table1.csv: header and one row per condition, in order.
    let (header, rows) = csv_rows(&dir.join("table1.csv"));
    assert_eq!(
        header,
        [
            "condition",
            "seeds",
            "box_distance_mean_m",
            "box_distance_ci95_low_m",
            "box_distance_ci95_high_m",
            "paper_box_distance_m",
            "pusher_avg_reward_final_mean",
            "pusher_avg_reward_final_ci95_low",
            "pusher_avg_reward_final_ci95_high",
        ]
    );
    assert_eq!(rows.len(), 3);
    assert_eq!(rows[0][0], "dynamic");
    assert_eq!(rows[0][1], "4");
    assert_eq!(rows[0][5], "1.6002");
    assert_eq!(rows[1][5], "0.2338");
    assert_eq!(rows[2][5], "", "no paper value for constant_0.3");
    let mean: f64 = rows[0][2].parse().expect("float");
    assert_eq!(mean, summary.conditions[0].box_distance_m.mean);

    // runs.csv: fixed columns + one per trial, one row per condition × seed.
    let (header, rows) = csv_rows(&dir.join("runs.csv"));
    assert_eq!(
        header[..9],
        [
            "condition",
            "seed",
            "total_box_distance_m",
            "box_displacement_m",
            "pusher_avg_reward_final",
            "pusher_reward_sum",
            "steps_run",
            "reward_updates",
            "broadcasts",
        ]
    );
    assert_eq!(
        header[9..],
        [
            "trial_1_box_distance_m",
            "trial_2_box_distance_m",
            "trial_3_box_distance_m"
        ]
    );
    assert_eq!(rows.len(), 12);
    assert_eq!((rows[4][0].as_str(), rows[4][1].as_str()), ("random", "1"));
    let r = run("random", 1, 0.2);
    let total: f64 = rows[4][2].parse().expect("float");
    assert_eq!(total, r.total_box_distance_m());
    let reward: f64 = rows[4][4].parse().expect("float");
    assert_eq!(reward, r.pusher_avg_reward_final());

    // summary.json parses back into the returned summary, with the promised shape.
    let json = read(&dir.join("summary.json"));
    let back: Summary = serde_json::from_slice(&json).expect("summary.json is a Summary");
    assert_eq!(back, summary);
    let v: serde_json::Value = serde_json::from_slice(&json).expect("json");
    assert_eq!(v["protocol"]["trials"], 3);
    assert_eq!(v["protocol"]["world"], "worlds/box_pushing.toml");
    let c0 = &v["conditions"][0];
    assert_eq!(c0["name"], "dynamic");
    assert_eq!(c0["seeds"], 4);
    assert!(c0["box_distance_m"]["mean"].is_f64());
    assert_eq!(
        c0["box_distance_m"]["ci95"].as_array().map(Vec::len),
        Some(2)
    );
    assert!(c0["pusher_avg_reward_final"]["ci95"].is_array());
    assert_eq!(c0["paper_box_distance_m"], 1.6002);
    assert!(v["conditions"][2]["paper_box_distance_m"].is_null());

    // table1.md: the caption and one table row per condition.
    let md = String::from_utf8(read(&dir.join("table1.md"))).expect("utf-8");
    assert!(md.contains("Sum over 3 trials"));
    assert_eq!(md.lines().filter(|l| l.starts_with("| ")).count(), 4);

    // The terminal table names every condition.
    let text = render_table(&summary);
    assert!(text.contains("constant_0.3") && text.contains("0.2338"));
}

#[test]
fn identical_input_gives_identical_files() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    let sa = write_outputs(&a, &protocol(), &conditions()).expect("valid input");
    let sb = write_outputs(&b, &protocol(), &conditions()).expect("valid input");
    assert_eq!(sa, sb);
    for name in OUTPUT_FILES {
        assert_eq!(read(&a.join(name)), read(&b.join(name)), "{name} differs");
    }
    // Overwriting an existing directory gives the same files again.
    write_outputs(&a, &protocol(), &conditions()).expect("valid input");
    for name in ["runs.csv", "table1.csv", "summary.json"] {
        assert_eq!(read(&a.join(name)), read(&b.join(name)), "{name} differs");
    }
}

#[test]
fn mismatched_curve_lengths_are_an_error() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let mut conds = conditions();
    conds[2].runs[3].pusher_reward_curve.truncate(5);
    let err = write_outputs(tmp.path(), &protocol(), &conds).expect_err("lengths differ");
    match &err {
        ExperimentError::CurveLengthMismatch {
            condition,
            seed,
            expected,
            found,
            ..
        } => assert_eq!(
            (condition.as_str(), *seed, *expected, *found),
            ("constant_0.3", 4, 12, 5)
        ),
        other => panic!("expected CurveLengthMismatch, got {other:?}"),
    }
    assert!(err.to_string().contains("constant_0.3"));
}

#[test]
fn unwritable_directory_names_the_path() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let file = tmp.path().join("not_a_dir");
    std::fs::write(&file, b"x").expect("write");
    let err = write_outputs(&file.join("out"), &protocol(), &conditions())
        .expect_err("a file is in the way");
    assert!(matches!(err, ExperimentError::Io { .. }), "{err}");
    assert!(err.to_string().contains("not_a_dir"), "{err}");
}

#[test]
fn a_single_seed_gives_degenerate_intervals() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let conds = vec![ConditionResult {
        name: "handcoded".into(),
        runs: vec![run("handcoded", 9, 0.7)],
    }];
    let s = write_outputs(tmp.path(), &protocol(), &conds).expect("one seed is fine");
    let d = &s.conditions[0].box_distance_m;
    assert_eq!((d.n, d.ci95), (1, [d.mean, d.mean]));
    assert_eq!(s.conditions[0].paper_box_distance_m, Some(1.2023));
}
