//! `lida inspect F.mcap --plot PNG`: a recorded trial drawn top down. The picture is a PNG of
//! the arena's aspect, each trial's picture is its own (the paths differ), and a trial the
//! recording does not have is an error that names the ones it has.

mod common;

use common::{lida, ok};
use std::path::Path;

/// (width, height) from a PNG's IHDR chunk, after checking its signature.
fn png_size(file: &Path) -> (u32, u32) {
    let bytes = std::fs::read(file).unwrap();
    assert_eq!(
        &bytes[..8],
        b"\x89PNG\r\n\x1a\n",
        "{} is a PNG",
        file.display()
    );
    assert_eq!(&bytes[12..16], b"IHDR");
    let be = |i: usize| u32::from_be_bytes(bytes[i..i + 4].try_into().unwrap());
    (be(16), be(20))
}

#[test]
fn inspect_plot_draws_each_recorded_trial_and_names_the_trials_it_has() {
    let dir = tempfile::tempdir().unwrap();
    let mcap = dir.path().join("run.mcap");
    ok(
        lida()
            .args(["run", "--trials", "2", "--steps", "200", "--record"])
            .arg(&mcap)
            .output()
            .unwrap(),
        "lida run --record",
    );
    let draw = |trial: Option<&str>, png: &Path| {
        let mut command = lida();
        command.arg("inspect").arg(&mcap).arg("--plot").arg(png);
        if let Some(t) = trial {
            command.args(["--trial", t]);
        }
        command.output().unwrap()
    };
    let (first, last) = (dir.path().join("t0.png"), dir.path().join("last.png"));
    let printed = ok(draw(Some("0"), &first), "inspect --plot --trial 0");
    assert!(
        printed.contains("channels"),
        "the inspection still prints: {printed}"
    );
    ok(draw(None, &last), "inspect --plot");
    // The paper arena is square: the picture is the plot's width plus the legend column wide.
    let (w, h) = png_size(&first);
    assert_eq!(w, 900);
    assert!(h > 600 && h < 900, "{w}×{h}");
    assert_eq!(png_size(&last), (w, h));
    assert_ne!(
        std::fs::read(&first).unwrap(),
        std::fs::read(&last).unwrap(),
        "trials 0 and 1 (the last) move differently, so their pictures differ"
    );
    let missing = draw(Some("7"), &dir.path().join("t7.png"));
    assert!(!missing.status.success());
    let stderr = String::from_utf8_lossy(&missing.stderr);
    assert!(
        stderr.contains("no frames of trial 7 (trials recorded: 0, 1)"),
        "{stderr}"
    );
}
