//! Damaged recordings, tried as a new user would: a recording cut at half its size verifies up
//! to its last whole chunk and says where it ends; a file that is not MCAP at all is named as
//! such by `lida inspect` and `lida replay --verify` (exit 1: nothing could be read).

mod common;

use common::{lida, ok};

#[test]
fn a_recording_cut_in_half_verifies_up_to_its_last_whole_chunk() {
    let dir = tempfile::tempdir().unwrap();
    let full = dir.path().join("run.mcap");
    ok(
        lida()
            .args(["run", "--trials", "2", "--steps", "200", "--record"])
            .arg(&full)
            .output()
            .unwrap(),
        "lida run --record",
    );
    let bytes = std::fs::read(&full).unwrap();
    let half = dir.path().join("half.mcap");
    std::fs::write(&half, &bytes[..bytes.len() / 2]).unwrap();
    let verified = ok(
        lida()
            .arg("replay")
            .arg(&half)
            .arg("--verify")
            .output()
            .unwrap(),
        "replay --verify of the half",
    );
    let cycles: u64 = verified
        .split_whitespace()
        .nth(1)
        .and_then(|n| n.parse().ok())
        .expect("verified N cycles");
    assert!(cycles > 50 && cycles < 402, "{verified}");
    assert!(
        verified.contains("the recording is unfinished"),
        "{verified}"
    );
    assert!(
        verified.contains(&format!("of {}", bytes.len() / 2)),
        "{verified}"
    );
    assert!(verified.contains("complete chunk"), "{verified}");
    let inspected = ok(
        lida().arg("inspect").arg(&half).output().unwrap(),
        "inspect",
    );
    assert!(
        inspected.contains("the recorder did not finish"),
        "{inspected}"
    );
    assert!(
        inspected.contains("lida.run"),
        "the metadata is read: {inspected}"
    );
}

#[test]
fn a_file_that_is_not_mcap_is_named_as_such() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("notes.mcap");
    std::fs::write(&file, "hello, not a recording\n").unwrap();
    for args in [vec!["inspect"], vec!["replay", "--verify"]] {
        let out = lida()
            .args(&args[..1])
            .arg(&file)
            .args(&args[1..])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        // A wrong-format input exits 2, as every unreadable input does (issue 20).
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(
            stderr.contains("not an MCAP recording"),
            "{args:?}: {stderr}"
        );
    }
}
