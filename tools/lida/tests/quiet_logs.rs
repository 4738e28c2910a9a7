//! A plain `lida launch` prints no warning a user can do nothing about: iceoryx2 warned
//! "No config file was loaded, a config with default values will be used." in every process
//! of a launch while a dead iceoryx2 node without its details file lay around (its cleanup of
//! such a node falls back to iceoryx2's global configuration, which searched the system for a
//! file). Faking such a node here would leave it behind for every other test (some cannot be
//! removed at all), so the test is that launches started and stopped together stay quiet.
//!
//! At a58068f the launcher also warned about dead nodes it could not remove, telling the user
//! to delete their folders "while no lida run is up", and folders of killed processes lay
//! around for hours. Now the launch decides for itself: a node folder whose process is gone is
//! removed, quietly, and one whose process lives is kept.

mod common;

use common::{assert_no_orphans, lida, root, run_id};
use std::path::PathBuf;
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

/// iceoryx2's node folders (its root is a compile-time constant in iceoryx2 0.10).
const NODES: &str = "/tmp/iceoryx2/nodes";

/// A node folder in iceoryx2's root, its details (as iceoryx2 0.10 writes them) naming
/// process `pid`, and no monitor: what a process killed mid-teardown leaves.
fn node_folder(pid: u32, tag: u32) -> PathBuf {
    let template =
        std::fs::read_to_string(root().join("tools/lida/tests/fixtures/iox2_node.details"));
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .subsec_nanos();
    let folder = PathBuf::from(NODES).join(format!("9{tag}{}{nanos:09}", std::process::id()));
    std::fs::create_dir_all(&folder).unwrap();
    let details = template
        .unwrap()
        .replace("process = PID", &format!("process = {pid}"));
    std::fs::write(folder.join("iox2_node.details"), details).unwrap();
    folder
}

#[test]
fn a_launch_removes_a_dead_processs_node_folder_quietly_and_keeps_a_live_ones() {
    let mut gone = std::process::Command::new("true").spawn().unwrap();
    let dead_pid = gone.id();
    gone.wait().unwrap();
    let (dead, live) = (node_folder(dead_pid, 1), node_folder(std::process::id(), 2));
    let run = run_id("stale-node");
    let out = quiet_launch(&run, &SHORT).wait_with_output().unwrap();
    let (dead_left, live_left) = (dead.exists(), live.exists());
    let _ = std::fs::remove_dir_all(&dead);
    let _ = std::fs::remove_dir_all(&live);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert_eq!(noisy(&stderr), Vec::<&str>::new(), "{stderr}");
    assert!(
        !dead_left,
        "the folder of process {dead_pid}, which is gone, was removed"
    );
    assert!(live_left, "the folder of a live process was kept");
    assert_no_orphans(&run);
}
