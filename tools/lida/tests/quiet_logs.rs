//! A plain `lida launch` prints no warning a user can do nothing about: iceoryx2 warned
//! "No config file was loaded, a config with default values will be used." on every launch
//! while a dead iceoryx2 node without its details file lay around (its cleanup of such a node
//! falls back to iceoryx2's global configuration, which searched the system for a file).

mod common;

use common::{assert_no_orphans, lida, processes_of, run_id};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};

/// iceoryx2 0.10's root path on Linux (a compile-time constant).
const IOX_NODES: &str = "/tmp/iceoryx2/nodes";

/// A short launch with the user's default log filter (no `RUST_LOG`, no `IOX2_LOG_LEVEL`),
/// its children inheriting it.
fn quiet_launch(run: &str, extra: &[&str]) -> Child {
    lida()
        .env_remove("RUST_LOG")
        .env_remove("IOX2_LOG_LEVEL")
        .args([
            "launch",
            "--trials",
            "1",
            "--steps",
            "20",
            "--run-id",
            run,
            "--listen",
            "tcp/127.0.0.1:0",
        ])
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

/// The iceoryx2 node folders whose details name `run`.
fn node_dirs_of(run: &str) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(IOX_NODES) else {
        return Vec::new();
    };
    entries
        .flatten()
        .map(|e| e.path())
        .filter(|dir| {
            std::fs::read_to_string(dir.join("iox2_node.details")).is_ok_and(|d| d.contains(run))
        })
        .collect()
}

/// Starts a long launch, waits until its components are up, then SIGKILLs every process of
/// it: their iceoryx2 nodes stay behind, dead. Returns the nodes' folders.
fn killed_launch(run: &str) -> Vec<PathBuf> {
    let mut child = quiet_launch(run, &["--trials", "100", "--steps", "500"]);
    let stderr = child.stderr.take().unwrap();
    let up = BufReader::new(stderr)
        .lines()
        .map_while(Result::ok)
        .any(|l| l.contains("all components up"));
    assert!(up, "the long launch did not come up");
    for pid in processes_of(run) {
        // SAFETY: kill(2) on a process of this test's own run; no memory is involved.
        unsafe { libc::kill(pid as libc::pid_t, libc::SIGKILL) };
    }
    let _ = child.wait();
    assert_no_orphans(run);
    node_dirs_of(run)
}

#[test]
fn a_launch_after_a_killed_one_cleans_up_without_a_warning() {
    let killed = run_id("quiet-killed");
    let dead = killed_launch(&killed);
    assert!(!dead.is_empty(), "the killed run left no iceoryx2 node");
    // Nodes caught while being removed: dead, and their details already gone.
    for dir in &dead {
        std::fs::remove_file(dir.join("iox2_node.details")).unwrap();
    }
    let run = run_id("quiet-after");
    let out = quiet_launch(&run, &[]).wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert_eq!(noisy(&stderr), Vec::<&str>::new(), "{stderr}");
    let left: Vec<&Path> = dead
        .iter()
        .map(PathBuf::as_path)
        .filter(|d| d.exists())
        .collect();
    assert!(left.is_empty(), "dead nodes left: {left:?}");
    assert_no_orphans(&run);
}

#[test]
fn launches_side_by_side_print_no_warning() {
    let dir = tempfile::tempdir().unwrap();
    let record = dir.path().join("run.mcap");
    let (ra, rb) = (run_id("quiet-a"), run_id("quiet-b"));
    // Two at once, one recording: nine processes each, starting and stopping together.
    let a = quiet_launch(&ra, &[]);
    let b = quiet_launch(&rb, &["--record", record.to_str().unwrap()]);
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
