//! A plain `lida launch` prints no warning a user can do nothing about: iceoryx2 warned
//! "No config file was loaded, a config with default values will be used." in every process
//! of a launch while a dead iceoryx2 node without its details file lay around (its cleanup of
//! such a node falls back to iceoryx2's global configuration, which searched the system for a
//! file). Faking such a node here would leave it behind for every other test (some cannot be
//! removed at all), so the test is that launches started and stopped together stay quiet.

mod common;

use common::{assert_no_orphans, lida, run_id};
use std::process::{Child, Stdio};

/// One trial of 20 steps.
const SHORT: [&str; 4] = ["--trials", "1", "--steps", "20"];

/// A launch (`extra`: its length and options) with the user's default log filter (no `RUST_LOG`, no `IOX2_LOG_LEVEL`),
/// its children inheriting it.
fn quiet_launch(run: &str, extra: &[&str]) -> Child {
    lida()
        .env_remove("RUST_LOG")
        .env_remove("IOX2_LOG_LEVEL")
        .args(["launch", "--run-id", run, "--listen", "tcp/127.0.0.1:0"])
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// The lines of `stderr` a user would read as a problem.
fn noisy(stderr: &str) -> Vec<&str> {
    stderr
        .lines()
        .filter(|l| l.contains("WARN") || l.contains("ERROR") || l.contains("config file"))
        .collect()
}

#[test]
fn launches_side_by_side_print_no_warning() {
    let dir = tempfile::tempdir().unwrap();
    let record = dir.path().join("run.mcap");
    let (ra, rb) = (run_id("quiet-a"), run_id("quiet-b"));
    // Two at once, one recording: nine processes each, starting and stopping together.
    let a = quiet_launch(&ra, &SHORT);
    let b = quiet_launch(
        &rb,
        &[&SHORT[..], &["--record", record.to_str().unwrap()]].concat(),
    );
    for (run, child) in [(&ra, a), (&rb, b)] {
        let out = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{run}: {stderr}");
        assert!(
            stderr.contains(&format!("run {run}")),
            "{run}: the launch's own output is there: {stderr}"
        );
        assert_eq!(noisy(&stderr), Vec::<&str>::new(), "{run}: {stderr}");
        assert_no_orphans(run);
    }
    assert!(record.exists(), "the recording launch recorded");
}
