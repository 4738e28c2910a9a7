//! Floods and strangers: while a launched lockstep run goes, a foreign client of its router
//! sends 10,000 messages a second on `lida/<run>/**` for the whole run: garbage, genuine
//! messages replayed or with their stamps changed (another run's id, a trial beyond the run, a
//! step beyond the trial, the cycle before), a start for another run, stops with a payload, a
//! report of no trials. The run must not crash, its report (but for the count of dropped
//! messages) and its trace equal `lida run`'s, and the drops are counted in the report.

mod common;

use common::{PORTS, free_endpoint, lida, ok, run_id};
use serde_json::Value;
use std::process::Stdio;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use zenoh::Wait;

/// Messages a second.
const RATE: f64 = 10_000.0;

/// A genuine message with its stamp changed in the `n`-th of five ways (none of them the
/// cycle due anywhere when it arrives), or `None` if that way does not apply.
fn restamped(genuine: &Value, n: usize, steps: u64) -> Option<Value> {
    let mut message = genuine.clone();
    let stamp = message.get_mut("stamp")?;
    let step = stamp["step"].as_u64()?;
    match n % 5 {
        0 => stamp["run_id"] = "a-stranger".into(),
        1 => stamp["trial"] = 1000.into(),
        2 => stamp["step"] = (steps + 5).into(),
        3 if step > 0 => stamp["step"] = (step - 1).into(),
        3 => return None,
        _ => return Some(message), // a replay: the cycle it was for is done when it comes back
    }
    Some(message)
}

/// What the flood sends as its `n`-th message: a key and a payload.
fn next_message(
    run: &str,
    n: usize,
    seen: &Mutex<Vec<(String, Value)>>,
    steps: u64,
) -> (String, Vec<u8>) {
    let key = |port: &str| format!("lida/{run}/{port}");
    match n % 10 {
        0..=3 => (key(PORTS[n / 10 % PORTS.len()]), b"{not json".to_vec()),
        4 => (
            key("control/start"),
            serde_json::json!({"run_id": "a-stranger", "seed": 1, "trials": 1, "steps": 1,
                "sample_every": 1, "tracked_fsm": "pusher"})
            .to_string()
            .into_bytes(),
        ),
        5 => (key("control/stop"), b"stop!".to_vec()),
        6 => (
            key("environment/report"),
            serde_json::json!({"trials": [], "tracked_reward_curve": [], "tracked_reward_sum": 0.0,
                "steps_run": 0, "reward_updates": 0, "broadcasts": 0, "missed_updates": 0})
            .to_string()
            .into_bytes(),
        ),
        _ => {
            let seen = seen.lock().unwrap();
            let changed = (!seen.is_empty())
                .then(|| &seen[n / 10 % seen.len()])
                .and_then(|(k, v)| Some((k.clone(), restamped(v, n / 10, steps)?)));
            match changed {
                Some((k, v)) => (k, v.to_string().into_bytes()),
                None => (key("sms/output"), b"[]".to_vec()),
            }
        }
    }
}

#[test]
fn a_flood_of_strangers_messages_changes_nothing_and_is_counted_in_the_report() {
    let dir = tempfile::tempdir().unwrap();
    let protocol = ["--seed", "4", "--trials", "2", "--steps", "600"];
    let want_trace = dir.path().join("want.jsonl");
    let expect = ok(
        lida()
            .args(["run", "--json", "--trace"])
            .arg(&want_trace)
            .args(protocol)
            .output()
            .unwrap(),
        "lida run",
    );
    let (run, endpoint) = (run_id("flood"), free_endpoint());
    let got_trace = dir.path().join("got.jsonl");
    let launch = lida()
        .args(["launch", "--json", "--run-id", &run, "--listen", &endpoint])
        .args(protocol)
        .arg("--trace")
        .arg(&got_trace)
        // Every message between processes over Zenoh: every consumer hears the flood.
        .args(["--placement", "examples/placements/zenoh_messages.toml"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let session = common::zenoh_session(&endpoint);
    // The genuine messages the flood changes: the latest one of each port.
    let seen = Arc::new(Mutex::new(Vec::<(String, Value)>::new()));
    let store = seen.clone();
    let _genuine = session
        .declare_subscriber(format!("lida/{run}/*/*"))
        .callback(move |sample| {
            let key = sample.key_expr().as_str().to_owned();
            if !PORTS.iter().any(|p| key.ends_with(p)) {
                return;
            }
            let Ok(value) = serde_json::from_slice::<Value>(&sample.payload().to_bytes()) else {
                return; // the flood's own garbage
            };
            let mut seen = store.lock().unwrap();
            match seen.iter_mut().find(|(k, _)| *k == key) {
                Some(slot) => slot.1 = value,
                None => seen.push((key, value)),
            }
        })
        .wait()
        .unwrap();
    let done = Arc::new(AtomicBool::new(false));
    let stop = done.clone();
    let flood_run = run.clone();
    let flood = std::thread::spawn(move || {
        let started = Instant::now();
        let mut sent = 0usize;
        while !stop.load(Ordering::Relaxed) {
            let due = (started.elapsed().as_secs_f64() * RATE) as usize;
            while sent < due {
                let (key, payload) = next_message(&flood_run, sent, &seen, 600);
                session.put(key, payload).wait().unwrap();
                sent += 1;
            }
            std::thread::sleep(Duration::from_micros(500));
        }
        (sent, started.elapsed().as_secs_f64())
    });
    let out = launch.wait_with_output().unwrap();
    done.store(true, Ordering::Relaxed);
    let (sent, seconds) = flood.join().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    eprintln!(
        "flood: {sent} messages in {seconds:.1} s ({:.0}/s)",
        sent as f64 / seconds
    );
    let mut got: Value = serde_json::from_str(&ok(out, "launch under a flood")).unwrap();
    let dropped = got
        .as_object_mut()
        .unwrap()
        .remove("dropped_messages")
        .and_then(|d| d.as_u64())
        .unwrap_or_else(|| panic!("no count of dropped messages in the report: {stderr}"));
    eprintln!("dropped and counted: {dropped}");
    let want: Value = serde_json::from_str(&expect).unwrap();
    assert_eq!(got, want, "the flood changed the run");
    assert_eq!(
        std::fs::read(&got_trace).unwrap(),
        std::fs::read(&want_trace).unwrap(),
        "the flood changed the trace"
    );
    // Most of the flood reaches a node or the launcher while they listen (some goes before
    // they subscribe or after they stop, some reaches two of them).
    assert!(
        dropped > 0 && dropped as f64 >= sent as f64 * 0.1,
        "{dropped} of {sent} counted"
    );
    assert!(stderr.contains("dropped a message"), "{stderr}");
}
