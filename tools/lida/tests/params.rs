//! Live parameters of any instance (`lida param get|set`), end to end through the `lida`
//! binary on a launched lockstep run: the attention codelet's `base_activation` set mid-run
//! changes the run from the stamp the codelet reports on (and not before), the change is in
//! the trace, the report and the recording, and `lida replay --verify` of that recording
//! holds; a misspelt field is refused naming it, with a did-you-mean, and the run goes on.

mod common;

use common::{assert_no_orphans, free_endpoint, lida, ok, run_id};
use std::path::Path;
use std::process::{Command, Stdio};

/// (trial, step) of each line of a trace, with the line.
fn lines(path: &Path) -> Vec<((u64, u64), String)> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            let at = (v["trial"].as_u64().unwrap(), v["step"].as_u64().unwrap());
            (at, l.to_owned())
        })
        .collect()
}

const RUN: [&str; 6] = ["--seed", "3", "--trials", "10", "--steps", "500"];

#[test]
fn a_live_base_activation_changes_the_run_from_its_stamp_and_verifies() {
    let dir = tempfile::tempdir().unwrap();
    let (plain, trace) = (
        dir.path().join("plain.jsonl"),
        dir.path().join("live.jsonl"),
    );
    let recording = dir.path().join("run.mcap");
    let run = lida()
        .arg("run")
        .args(RUN)
        .arg("--trace")
        .arg(&plain)
        .output();
    ok(run.unwrap(), "lida run");
    let (id, endpoint) = (run_id("liveparam"), free_endpoint());
    let launch = lida()
        .args(["launch", "--run-id", &id, "--listen", &endpoint, "--json"])
        .args(RUN)
        .arg("--trace")
        .arg(&trace)
        .arg("--record")
        .arg(&recording)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    common::wait_for_trace(&trace, "the run did not start");
    let get = || {
        let out = lida()
            .args(["param", "get", "--run-id", &id, "--connect", &endpoint])
            .arg("attention.base_activation")
            .output()
            .unwrap();
        ok(out, "lida param get").trim().to_owned()
    };
    let set = |value: &str| {
        let out = lida()
            .args(["param", "set", "--run-id", &id, "--connect", &endpoint])
            .args(["attention.base_activation", value])
            .output()
            .unwrap();
        let said = ok(out, "lida param set");
        let what = format!("attention.base_activation = {value}");
        assert!(said.contains(&what), "{said}");
        let (trial, step) = common::switched_at(&said);
        (u64::from(trial), u64::from(step))
    };
    assert_eq!(get(), "1.0");
    // 0: the codelet's coalitions (0 + 0.1 per structure) stay under the workspace's
    // threshold of 0.5, so nothing is broadcast and nothing learnt; then 1.0 again.
    let off = set("0");
    assert_eq!(get(), "0");
    let on = set("1.0");
    assert!(off < on, "{off:?} then {on:?}");
    let out = launch.wait_with_output().unwrap();
    let report: serde_json::Value = serde_json::from_str(&ok(out, "lida launch")).unwrap();

    // Each update by the cycle that made it (the broadcast of the next step cues it): before
    // the first change the run is the run without it, line for line; none is made between
    // the changes; updates go on after the second.
    let made = |l: &((u64, u64), String)| (l.0.0, l.0.1 + 1);
    let (plain, live) = (lines(&plain), lines(&trace));
    let split = |l: &[((u64, u64), String)]| l.iter().position(|x| made(x) >= off).unwrap();
    let (p, l) = (split(&plain), split(&live));
    assert_eq!(
        p, l,
        "the same updates before trial {} step {}",
        off.0, off.1
    );
    assert_eq!(plain[..p], live[..l]);
    assert!(
        plain[p..].iter().any(|x| made(x) < on),
        "the plain run learnt meanwhile"
    );
    assert!(live[l..].iter().all(|x| made(x) >= on), "{:?}", live[l]);
    assert!(live.len() > l, "no update after the second change");
    let text = std::fs::read_to_string(&trace).unwrap();
    for (at, value) in [(off, "0"), (on, "1.0")] {
        let (trial, step) = at;
        let event =
            format!("trial {trial} step {step}: attention.base_activation = {value} (live)");
        assert!(text.contains(&event), "{event}");
    }

    // In the report and in the recording.
    let changes = &report["param_changes"];
    assert_eq!(changes[0]["instance"], "attention", "{changes}");
    assert_eq!(
        (&changes[0]["value"], &changes[1]["value"]),
        (&0.into(), &1.0.into())
    );
    let stamp = |c: &serde_json::Value| (c["trial"].as_u64().unwrap(), c["step"].as_u64().unwrap());
    assert_eq!((stamp(&changes[0]), stamp(&changes[1])), (off, on));
    let inspected = ok(
        lida().arg("inspect").arg(&recording).output().unwrap(),
        "inspect",
    );
    let channel = format!("lida/{id}/attention/param/applied");
    assert!(inspected.contains(&channel), "{inspected}");
    let verify = lida()
        .arg("replay")
        .arg(&recording)
        .arg("--verify")
        .output();
    let verified = ok(verify.unwrap(), "replay --verify");
    assert!(verified.contains("2 live parameter change"), "{verified}");
    assert_no_orphans(&id);
}

#[test]
fn a_misspelt_field_is_refused_naming_it_and_the_run_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let trace = dir.path().join("trace.jsonl");
    let (id, endpoint) = (run_id("misspelt-param"), free_endpoint());
    let mut launch = lida()
        .args(["launch", "--run-id", &id, "--listen", &endpoint])
        .args(["--trials", "1", "--steps", "200000", "--trace"])
        .arg(&trace)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    common::wait_for_trace(&trace, "the run did not start");
    let set = |field: &str, value: &str| {
        lida()
            .args([
                "param",
                "set",
                "--run-id",
                &id,
                "--connect",
                &endpoint,
                field,
                value,
            ])
            .output()
            .unwrap()
    };
    let misspelt = set("attention.base_activaton", "0.5");
    let negative = set("attention.base_activation", "-1");
    let running = launch.try_wait().unwrap().is_none();
    Command::new("kill")
        .args(["-INT", &launch.id().to_string()])
        .status()
        .unwrap();
    let _ = launch.wait();
    let said = String::from_utf8_lossy(&misspelt.stderr);
    assert!(!misspelt.status.success(), "{said}");
    assert!(
        said.contains("attention.base_activaton: unknown parameter `base_activaton`")
            && said.contains("did you mean `base_activation`?"),
        "{said}"
    );
    let said = String::from_utf8_lossy(&negative.stderr);
    assert!(!negative.status.success(), "{said}");
    assert!(said.contains("attention.base_activation"), "{said}");
    assert!(running, "the run stopped");
    assert_no_orphans(&id);
}
