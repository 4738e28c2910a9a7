//! `lida sweep` end to end: the paper's sweep gives `lida experiment`'s numbers and its θ = 0
//! control equals constant_0.5 bit for bit; a sweep killed with SIGKILL (or stopped with Ctrl-C) and run again ends
//! with exactly the rows of an uninterrupted one; a bad cell exits 2 naming the sweep file's
//! line; a resumed sweep whose file changed is refused; three shards merged give the rows of
//! the whole sweep, and merging refuses another sweep's shard.

mod common;

use common::results::{SAME_ROWS, rows};
use common::{lida, ok, root};
use rusqlite::types::Value;
use rusqlite::{Connection, OpenFlags};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Runs `lida sweep file --out out` plus `extra` and returns its stderr (its stdout, the
/// table of cell means, is checked to name each cell's label).
fn sweep(file: &Path, out: &Path, extra: &[&str]) -> String {
    let output = lida()
        .arg("sweep")
        .arg(file)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "lida sweep: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    let table = String::from_utf8(output.stdout).unwrap();
    let db = out.join("results.sqlite");
    for label in rows(&db, "SELECT label FROM cells") {
        let Value::Text(label) = &label[0] else {
            panic!("a label is text")
        };
        assert!(table.contains(label.as_str()), "{label} in\n{table}");
    }
    String::from_utf8(output.stderr).unwrap()
}

/// experiments/paper.toml with a short protocol (2 seeds, 2 trials, 100 steps), written to
/// `dir`.
fn short_paper(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(root().join("experiments/paper.toml")).unwrap();
    let mut short = String::new();
    for line in text.lines() {
        let line = match line.split(" =").next() {
            Some("seeds") => "seeds = [0, 1]",
            Some("trials") => "trials = 2",
            Some("steps") => "steps = 100",
            _ => line,
        };
        short.push_str(line);
        short.push('\n');
    }
    assert_ne!(short, text, "the protocol lines were replaced");
    let file = dir.join("paper.toml");
    std::fs::write(&file, short).unwrap();
    file
}

/// Per (label, seed): box distance, displacement, pusher's average reward, report JSON.
type RunsByLabel = BTreeMap<(String, i64), (f64, f64, f64, String)>;

fn runs_by_label(db: &Path) -> RunsByLabel {
    rows(
        db,
        "SELECT label, seed, box_distance_m, box_displacement_m, pusher_avg_reward, metrics \
         FROM runs JOIN cells USING (cell)",
    )
    .into_iter()
    .map(|r| match &r[..] {
        [
            Value::Text(l),
            Value::Integer(s),
            Value::Real(d),
            Value::Real(x),
            Value::Real(p),
            Value::Text(m),
        ] => ((l.clone(), *s), (*d, *x, *p, m.clone())),
        other => panic!("unexpected row {other:?}"),
    })
    .collect()
}

#[test]
fn the_paper_sweep_gives_experiments_numbers_and_theta0_equals_constant_half() {
    let dir = tempfile::tempdir().unwrap();
    let file = short_paper(dir.path());
    let out = dir.path().join("sweep");
    sweep(&file, &out, &[]);
    let db = out.join("results.sqlite");
    let runs = runs_by_label(&db);
    assert_eq!(runs.len(), 8 * 2, "8 cells × 2 seeds");
    let given = std::fs::read_to_string(&file).unwrap();
    assert_eq!(
        rows(&db, "SELECT value FROM sweep WHERE key = 'file'"),
        [[Value::Text(given)]],
        "the sweep file as given"
    );
    let experiment = dir.path().join("experiment");
    let args = [
        "experiment",
        "--seeds",
        "2",
        "--trials",
        "2",
        "--steps",
        "100",
        "--out",
    ];
    ok(
        lida().args(args).arg(&experiment).output().unwrap(),
        "lida experiment",
    );
    let csv = std::fs::read_to_string(experiment.join("runs.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let column = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (d, x, p) = (
        column("total_box_distance_m"),
        column("box_displacement_m"),
        column("pusher_avg_reward_final"),
    );
    let mut compared = 0;
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        let key = (f[0].to_owned(), f[1].parse::<i64>().unwrap());
        let got = &runs[&key];
        let number = |k: usize| f[k].parse::<f64>().unwrap();
        assert_eq!(got.0, number(d), "{key:?} box distance");
        assert_eq!(got.1, number(x), "{key:?} box displacement");
        assert_eq!(got.2, number(p), "{key:?} pusher's average reward");
        compared += 1;
    }
    assert_eq!(compared, 6 * 2, "every paper condition and seed compared");
    // `lida experiment` runs through the sweep's machinery too: `lida run` is the independent
    // reference for a whole report.
    for (label, agent, seed) in [
        ("dynamic", "agent_configs/dynamic.toml", 1),
        ("handcoded", "agent_configs/handcoded.toml", 0),
    ] {
        let report = ok(
            lida()
                .args(["run", "--agent", agent, "--trials", "2", "--steps", "100"])
                .args(["--seed", &seed.to_string(), "--json"])
                .output()
                .unwrap(),
            "lida run",
        );
        let direct: serde_json::Value = serde_json::from_str(&report).unwrap();
        let swept: serde_json::Value =
            serde_json::from_str(&runs[&(label.into(), seed)].3).unwrap();
        assert_eq!(swept, direct, "{label} seed {seed}: the whole report");
    }
    let trials = |label: &str| {
        rows(
            &db,
            &format!(
                "SELECT seed, trial, box_distance_m, box_displacement_m, per_box, pusher_reward, fsm \
                 FROM trials JOIN cells USING (cell) WHERE label = '{label}' ORDER BY seed, trial"
            ),
        )
    };
    for seed in [0, 1] {
        let half = &runs[&("constant_0.5".to_owned(), seed)];
        assert_eq!(
            &runs[&("dynamic_theta0".to_owned(), seed)],
            half,
            "seed {seed}"
        );
        assert_ne!(
            &runs[&("constant_1.0".to_owned(), seed)],
            half,
            "seed {seed}"
        );
    }
    let (theta0, half) = (trials("dynamic_theta0"), trials("constant_0.5"));
    assert_eq!(theta0.len(), 2 * 2);
    assert_eq!(theta0, half, "per trial too, mean β and (n, s) included");
    let Value::Text(fsm) = &half[0][6] else {
        panic!("fsm is JSON text")
    };
    assert!(fsm.contains("\"mean_beta\":0.5"), "{fsm}");
}

/// A sweep of 16 runs: two agents × two initial Q values × four seeds, each long enough
/// (2 × 1500 steps) that a kill lands between the first runs and the last.
fn killable_sweep(dir: &Path) -> PathBuf {
    let file = dir.join("kill.toml");
    std::fs::write(
        &file,
        "name = \"kill\"\n\
         agents = [\"agent_configs/dynamic.toml\", \"agent_configs/constant_0.5.toml\"]\n\
         worlds = [\"world_configs/paper_arena.toml\"]\n\
         seeds = { from = 0, count = 4 }\ntrials = 2\nsteps = 1500\n\
         [[axis]]\npath = \"agent:sms.initial_q\"\nvalues = [0.0, 0.5]\n",
    )
    .unwrap();
    file
}

fn count_runs(db: &Path) -> i64 {
    if !db.exists() {
        return 0;
    }
    let Ok(conn) = Connection::open_with_flags(db, OpenFlags::SQLITE_OPEN_READ_ONLY) else {
        return 0;
    };
    conn.query_row("SELECT COUNT(*) FROM runs", [], |r| r.get(0))
        .unwrap_or(0)
}

/// How a test stops a sweep halfway.
#[derive(Clone, Copy, PartialEq)]
enum Stop {
    /// SIGKILL: the runs in flight are lost.
    Kill,
    /// SIGINT, as Ctrl-C sends: the runs in flight are finished, the sweep exits 130.
    Interrupt,
}

/// Stops a one-job sweep once it has written 3 runs, runs it again, and checks that it ends
/// with exactly the rows of an uninterrupted sweep.
fn stopped_and_rerun_equals_uninterrupted(stop: Stop) {
    let dir = tempfile::tempdir().unwrap();
    let file = killable_sweep(dir.path());
    let whole = dir.path().join("whole");
    sweep(&file, &whole, &[]);
    let killed = dir.path().join("killed");
    let mut child = lida()
        .arg("sweep")
        .arg(&file)
        .arg("--out")
        .arg(&killed)
        .args(["--jobs", "1"])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let db = killed.join("results.sqlite");
    let watchdog = Instant::now() + Duration::from_secs(120);
    while count_runs(&db) < 3 {
        assert!(
            Instant::now() < watchdog,
            "no runs written within the watchdog"
        );
        assert!(child.try_wait().unwrap().is_none(), "the sweep ended early");
        std::thread::sleep(Duration::from_millis(20));
    }
    match stop {
        Stop::Kill => child.kill().unwrap(),
        Stop::Interrupt => {
            let pid = child.id().to_string();
            let sent = std::process::Command::new("kill")
                .args(["-INT", &pid])
                .status()
                .unwrap();
            assert!(sent.success());
        }
    }
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    if stop == Stop::Interrupt {
        assert_eq!(out.status.code(), Some(130), "{stderr}");
        assert!(stderr.contains("run the same command again"), "{stderr}");
    }
    let before = count_runs(&db);
    assert!(
        before < 16,
        "stopped halfway, not at the end ({before} runs)"
    );
    let rerun = sweep(&file, &killed, &[]);
    assert!(rerun.contains(&format!("{before} already")), "{rerun}");
    let (a, b) = (whole.join("results.sqlite"), db);
    for sql in SAME_ROWS {
        let (whole, resumed) = (rows(&a, sql), rows(&b, sql));
        assert!(!whole.is_empty());
        assert_eq!(resumed, whole, "{sql}");
    }
    assert_eq!(rows(&b, "SELECT * FROM runs").len(), 16);
    assert_eq!(rows(&b, "SELECT * FROM trials").len(), 16 * 2);
    let again = sweep(&file, &killed, &[]);
    assert!(again.contains("16 already"), "{again}");
}

#[test]
fn a_sweep_killed_with_sigkill_and_rerun_ends_with_the_rows_of_an_uninterrupted_one() {
    stopped_and_rerun_equals_uninterrupted(Stop::Kill);
}

#[test]
fn a_sweep_stopped_with_ctrl_c_finishes_its_run_exits_130_and_resumes_to_the_same_rows() {
    stopped_and_rerun_equals_uninterrupted(Stop::Interrupt);
}

/// `lida sweep merge out shards...`: its exit code and stderr.
fn merge(out: &Path, shards: &[PathBuf]) -> (Option<i32>, String) {
    let output = lida()
        .args(["sweep", "merge"])
        .arg(out)
        .args(shards)
        .output()
        .unwrap();
    (
        output.status.code(),
        String::from_utf8(output.stderr).unwrap(),
    )
}

#[test]
fn three_shards_merged_give_the_rows_of_the_whole_sweep() {
    let dir = tempfile::tempdir().unwrap();
    let file = short_paper(dir.path());
    let whole = dir.path().join("whole");
    sweep(&file, &whole, &[]);
    let shards: Vec<PathBuf> = (0..3).map(|i| dir.path().join(format!("s{i}"))).collect();
    for (i, out) in shards.iter().enumerate() {
        let err = sweep(&file, out, &["--shard", &format!("{i}/3")]);
        assert!(err.contains(&format!("in shard {i}/3")), "{err}");
        // Pair k = cell × 2 + seed number (seeds [0, 1]) is in shard k mod 3.
        let pairs = rows(&out.join("results.sqlite"), "SELECT cell, seed FROM runs");
        assert_eq!(pairs.len(), if i == 0 { 6 } else { 5 }, "shard {i}");
        for pair in pairs {
            let [Value::Integer(cell), Value::Integer(seed)] = pair[..] else {
                panic!("{pair:?}")
            };
            assert_eq!((cell * 2 + seed) % 3, i as i64, "cell {cell} seed {seed}");
        }
    }
    let merged = dir.path().join("merged");
    let (code, err) = merge(&merged, &shards);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("16 runs in"), "{err}");
    let (a, b) = (whole.join("results.sqlite"), merged.join("results.sqlite"));
    for sql in SAME_ROWS {
        let (whole, merged) = (rows(&a, sql), rows(&b, sql));
        assert!(!whole.is_empty());
        assert_eq!(merged, whole, "{sql}");
    }
    let (code, err) = merge(&merged, &shards[1..]);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        err.contains("5 runs, 0 new"),
        "merging again adds nothing: {err}"
    );
    assert_eq!(rows(&b, SAME_ROWS[0]), rows(&a, SAME_ROWS[0]));
    // A shard of another sweep file (one more seed) is refused, naming it.
    let text = std::fs::read_to_string(&file).unwrap();
    let other_file = dir.path().join("other.toml");
    std::fs::write(
        &other_file,
        text.replace("seeds = [0, 1]", "seeds = [0, 1, 2]"),
    )
    .unwrap();
    let other = dir.path().join("other");
    sweep(&other_file, &other, &["--shard", "2/3"]);
    let (code, err) = merge(&merged, std::slice::from_ref(&other));
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("another sweep file") && err.contains(&other.display().to_string()),
        "{err}"
    );
    assert_eq!(rows(&b, SAME_ROWS[0]), rows(&a, SAME_ROWS[0]), "unchanged");
}

/// `lida sweep` of a file with `body` after a valid head: its exit code and stderr.
fn sweep_error(body: &str) -> (Option<i32>, String) {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("bad.toml");
    let head = "name = \"bad\"\nagents = [\"agent_configs/dynamic.toml\"]\n\
                worlds = [\"world_configs/paper_arena.toml\"]\nseeds = [0]\ntrials = 1\nsteps = 5\n";
    std::fs::write(&file, format!("{head}{body}")).unwrap();
    let out = lida()
        .arg("sweep")
        .arg(&file)
        .arg("--out")
        .arg(dir.path().join("out"))
        .output()
        .unwrap();
    assert!(
        !dir.path().join("out/results.sqlite").exists(),
        "nothing ran"
    );
    (out.status.code(), String::from_utf8(out.stderr).unwrap())
}

#[test]
fn a_bad_cell_exits_2_naming_the_sweep_files_line() {
    let (code, err) = sweep_error(
        "\n[[axis]]\npath = \"agent:sms.initial_q\"\nvalues = [0.0]\n\
         [[axis]]\npath = \"agent:sms.gamma\"\nvalues = [0.9, \"high\"]\n",
    );
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("bad.toml:11:"),
        "the second axis's line: {err}"
    );
    assert!(err.contains("sms.gamma"), "{err}");
    let (code, err) = sweep_error(
        "[[cell]]\nlabel = \"heavy\"\nagent = \"agent_configs/dynamic.toml\"\n\
         set = { \"world:box.box_midle.mass\" = 1.0 }\n",
    );
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("bad.toml:7:"), "the cell's line: {err}");
    assert!(err.contains("did you mean `box_middle`"), "{err}");
    let (code, err) = sweep_error("[[axis]]\npath = \"sms.gamma\"\nvalues = [0.9]\n");
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("bad.toml:7:") && err.contains("agent:"),
        "{err}"
    );
}

#[test]
fn a_resumed_sweep_whose_file_changed_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("s.toml");
    let text = |q: &str| {
        format!(
            "name = \"s\"\nagents = [\"agent_configs/dynamic.toml\"]\n\
             worlds = [\"world_configs/paper_arena.toml\"]\nseeds = [0]\ntrials = 1\nsteps = 5\n\
             [[axis]]\npath = \"agent:sms.initial_q\"\nvalues = [{q}]\n"
        )
    };
    std::fs::write(&file, text("0.0")).unwrap();
    let out = dir.path().join("out");
    sweep(&file, &out, &[]);
    std::fs::write(&file, text("0.25")).unwrap();
    let again = lida()
        .arg("sweep")
        .arg(&file)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&again.stderr);
    assert_eq!(again.status.code(), Some(2), "{err}");
    assert!(err.contains("the sweep file changed"), "{err}");
    assert_eq!(
        rows(&out.join("results.sqlite"), "SELECT * FROM runs").len(),
        1
    );
}
