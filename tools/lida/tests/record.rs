//! Recordings, read back by the independent Python `mcap` reader (with CRC validation):
//! `lida run --record` and `lida launch --record` write every message of every cycle and every
//! substep frame, and the placements record byte-identical messages; the Foxglove channels
//! pass Foxglove's own SDK; `lida record` of a live run finishes its file on Ctrl-C, and after
//! SIGKILL the chunks already written stay readable; a launched run whose recorder is killed
//! goes on to the same end, and the launch then fails saying the recording misses the rest.

mod common;

use common::{PORTS, assert_no_orphans, free_endpoint, lida, ok, processes_of, root, run_id};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Runs `cmd` and asserts it succeeded.
/// Runs `cmd`, which must succeed; returns its standard error.
fn succeed(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "{stderr}");
    stderr
}

/// The CPUs this process may run on (`Cpus_allowed_list` of /proc/self/status, e.g. `0-3,6`).
fn allowed_cpus() -> Vec<usize> {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    let list = status
        .lines()
        .find_map(|l| l.strip_prefix("Cpus_allowed_list:"))
        .unwrap();
    let mut cpus = Vec::new();
    for range in list.trim().split(',') {
        let (from, to) = range.split_once('-').unwrap_or((range, range));
        cpus.extend(from.parse::<usize>().unwrap()..=to.parse().unwrap());
    }
    cpus
}

/// The recorder's last words say which CPUs it ran on: `, on CPU 0,1)`.
fn recorded_on(stderr: &str) -> Option<&str> {
    let line = stderr.lines().find(|l| l.starts_with("recorded "))?;
    line.rsplit_once(", on CPU ")?.1.strip_suffix(')')
}

fn python_read(file: &Path, truncated: bool) -> serde_json::Value {
    let mut cmd = Command::new("python3");
    cmd.arg(root().join("tests/python/read_mcap.py")).arg(file);
    if truncated {
        cmd.arg("--truncated");
    }
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "python mcap: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn in_process_and_distributed_recordings_hold_the_same_messages() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("run.mcap"), dir.path().join("launch.mcap"));
    let common = ["--seed", "3", "--trials", "2", "--steps", "70"];
    succeed(lida().arg("run").args(common).arg("--record").arg(&a));
    // `lida run` stamps its messages with run id run-<seed>: launch under the same id.
    let launch = || {
        let mut cmd = lida();
        cmd.arg("launch")
            .args(common)
            .args(["--run-id", "run-3", "--listen"])
            .arg(free_endpoint());
        cmd
    };
    let stderr = succeed(launch().arg("--record").arg(&b));
    // The launcher's recorder runs on a CPU of its own, the last one, where there are two;
    // with `recorder_core = "shared"` (below) on every CPU.
    let cpus = allowed_cpus();
    let every = cpus
        .iter()
        .map(usize::to_string)
        .collect::<Vec<_>>()
        .join(",");
    let own = if cpus.len() > 1 {
        cpus.last().unwrap().to_string()
    } else {
        every.clone()
    };
    assert_eq!(recorded_on(&stderr), Some(own.as_str()), "{stderr}");
    // A third: frames over Zenoh (substep frames as raw bytes on `environment/substeps`).
    let c = dir.path().join("zenoh-frames.mcap");
    let placement = dir.path().join("zenoh-frames.toml");
    std::fs::write(
        &placement,
        "frames = \"zenoh\"\nrecorder_core = \"shared\"\n[[process]]\ncomponents = [\"environment\"]\n[[process]]\n\
         components = [\"sensory_memory\", \"pam\", \"csm\", \"attention\", \
         \"global_workspace\", \"procedural_memory\", \"action_selection\", \"sms\"]\n",
    )
    .unwrap();
    let stderr = succeed(
        launch()
            .arg("--placement")
            .arg(&placement)
            .arg("--record")
            .arg(&c),
    );
    assert_eq!(recorded_on(&stderr), Some(every.as_str()), "{stderr}");
    let (ra, rb) = (python_read(&a, false), python_read(&b, false));
    // The high-rate frames: five substeps per applied step, the same in every placement
    // (in process, over shared memory, over Zenoh).
    let rc = python_read(&c, false);
    let substeps = "lida/run-3/environment/substeps";
    for r in [&ra, &rb, &rc] {
        assert_eq!(r["counts"][substeps], 2 * 70 * 5, "{substeps}");
        assert_eq!(r["sha256"][substeps], ra["sha256"][substeps], "{substeps}");
        assert_eq!(
            r["sha256"]["lida/run-3/sms/output"],
            ra["sha256"]["lida/run-3/sms/output"]
        );
    }
    for port in PORTS {
        let key = format!("lida/run-3/{port}");
        assert_eq!(
            ra["counts"][&key],
            2 * 71,
            "{key}: one message per cycle, in process"
        );
        assert_eq!(
            rb["counts"][&key],
            2 * 71,
            "{key}: one message per cycle, distributed"
        );
        assert_eq!(
            ra["sha256"][&key], rb["sha256"][&key],
            "{key}: the same bytes in both placements"
        );
    }
    // Foxglove: a scene and a robot transform per frame, under Foxglove's schema names.
    for r in [&ra, &rb] {
        assert_eq!(r["counts"]["/lida/scene"], 2 * 71);
        assert_eq!(r["counts"]["/lida/tf"], 2 * 71);
        let schemas: Vec<&str> = r["schemas"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap())
            .collect();
        assert!(
            schemas.contains(&"foxglove.SceneUpdate")
                && schemas.contains(&"foxglove.FrameTransform"),
            "{schemas:?}"
        );
    }
    assert_eq!(ra["sha256"]["/lida/scene"], rb["sha256"]["/lida/scene"]);
    // Foxglove's own SDK (PyPI foxglove-sdk) schemas; every scene and transform decoded by
    // Google's protobuf from the recorded schema, rebuilt and encoded again by the SDK: field
    // names, types and enum values as Foxglove defines them, the same bytes.
    let out = Command::new("python3")
        .arg(root().join("tests/python/check_foxglove.py"))
        .arg(&b)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "foxglove-sdk: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let checked: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(checked["checked"]["foxglove.SceneUpdate"], 2 * 71);
    assert_eq!(checked["checked"]["foxglove.FrameTransform"], 2 * 71);
    assert_eq!(ra["counts"]["lida/run-3/environment/trial"], 2);
    assert_eq!(
        ra["sha256"]["lida/run-3/environment/trial"],
        rb["sha256"]["lida/run-3/environment/trial"]
    );
    for r in [&ra, &rb] {
        let meta = &r["metadata"]["lida.run"];
        assert_eq!(meta["seed"], "3");
        assert!(
            meta["agent_config"]
                .as_str()
                .unwrap()
                .contains("learning_rate"),
            "{meta}"
        );
        assert!(
            meta["world_config"].as_str().unwrap().contains("step_s"),
            "{meta}"
        );
        assert_eq!(meta["git_revision"].as_str().unwrap().len(), 40, "{meta}");
    }
    // Both verify: every motor command and reward update recomputes from the recorded configs.
    for file in [&a, &b] {
        let out = lida()
            .args(["replay", "--verify"])
            .arg(file)
            .output()
            .unwrap();
        let said = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success() && said.contains("verified 142 cycles"),
            "{said} {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    // lida inspect agrees with the independent reader and finds no gap.
    let out = lida().args(["inspect", "--json"]).arg(&b).output().unwrap();
    let inspection: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(inspection["has_summary"], true);
    for channel in inspection["channels"].as_array().unwrap() {
        let topic = channel["topic"].as_str().unwrap();
        assert_eq!(channel["messages"], rb["counts"][topic], "{topic}");
        assert_eq!(channel["gaps"], 0, "{topic}");
    }
}

/// A launched recording's log times were the order messages reached the recorder (never going
/// back in time), up to seconds after their stamps; in process they were the stamps'.
#[test]
fn a_launched_recording_logs_every_message_at_its_stamps_virtual_time_as_in_process() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("run.mcap"), dir.path().join("launch.mcap"));
    let common = ["--seed", "4", "--trials", "3", "--steps", "60"];
    succeed(lida().arg("run").args(common).arg("--record").arg(&a));
    succeed(
        lida()
            .arg("launch")
            .args(common)
            .args(["--run-id", "run-4", "--listen"])
            .arg(free_endpoint())
            .arg("--record")
            .arg(&b),
    );
    let (ra, rb) = (python_read(&a, false), python_read(&b, false));
    let (want, got) = (&ra["log_times"], &rb["log_times"]);
    let topics = want.as_object().unwrap();
    // Every channel of the in-process recording: the cycle's ports, the frames and substeps,
    // the trial ends, and the Foxglove channels drawn from them.
    for topic in [
        "lida/run-4/environment/trial",
        "lida/run-4/sms/output",
        "/lida/scene",
    ] {
        assert!(topics.contains_key(topic), "{topic} in {:?}", topics.keys());
    }
    for (topic, times) in topics {
        assert_eq!(
            &got[topic], times,
            "{topic}: log times launched vs in process"
        );
    }
    // The launched recording's own channels (stats, the start) come at the virtual time of
    // the messages before them: within the run's span.
    let end = topics["lida/run-4/environment/frame"].as_array().unwrap();
    let last = end.last().unwrap().as_u64().unwrap();
    for (topic, times) in got.as_object().unwrap() {
        for t in times.as_array().unwrap() {
            assert!(
                t.as_u64().unwrap() <= last,
                "{topic}: {t} after the last frame {last}"
            );
        }
    }
}

#[test]
fn an_external_components_channel_has_its_declared_schema_file() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("python_attention.mcap");
    let graph = root().join("agent_configs/graphs/python_attention.toml");
    let id = run_id("recpy");
    succeed(
        lida()
            .arg("launch")
            .arg("--graph")
            .arg(&graph)
            .args(["--run-id", &id, "--listen", &free_endpoint()])
            .args(["--trials", "1", "--steps", "20", "--record"])
            .arg(&file),
    );
    let read = python_read(&file, false);
    let coalition = format!("lida/{id}/attention/coalition");
    assert_eq!(read["counts"][&coalition], 21, "one coalition a cycle");
    let declared =
        std::fs::read_to_string(root().join("tools/components/schemas/coalition.json")).unwrap();
    let channel = &read["channels"][&coalition];
    assert_eq!(channel["schema"], "lida.Coalition", "{channel}");
    assert_eq!(
        channel["schema_data"].as_str(),
        Some(declared.as_str()),
        "the external's declared schema file, as it is"
    );
    // The file is pretty-printed; the recorder's generated schemas are compact JSON: the bytes
    // tell which one the channel got.
    let compact: serde_json::Value = serde_json::from_str(&declared).unwrap();
    assert_ne!(
        channel["schema_data"].as_str(),
        Some(compact.to_string().as_str())
    );
    // The built-in components' channels keep their generated schemas.
    let situation = &read["channels"][&format!("lida/{id}/csm/situation")];
    assert_eq!(situation["schema"], "lida.Situation", "{situation}");
    assert_eq!(read["counts"][&format!("lida/{id}/environment/frame")], 21);
    assert_no_orphans(&id);
}

/// A long launched run to record from outside; stopped on drop.
struct Live(std::process::Child);

impl Drop for Live {
    fn drop(&mut self) {
        let _ = Command::new("kill")
            .args(["-INT", &self.0.id().to_string()])
            .status();
        let _ = self.0.wait();
    }
}

fn live(run: &str, endpoint: &str) -> Live {
    Live(
        lida()
            .args([
                "launch", "--trials", "1000", "--steps", "500", "--run-id", run, "--listen",
                endpoint,
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    )
}

fn recorder(run: &str, endpoint: &str, file: &Path) -> std::process::Child {
    lida()
        .args(["record", "--run-id", run, "--connect", endpoint, "-o"])
        .arg(file)
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

fn wait_for_size(file: &Path, bytes: u64) {
    let deadline = Instant::now() + Duration::from_secs(60);
    while std::fs::metadata(file).map_or(0, |m| m.len()) < bytes {
        assert!(Instant::now() < deadline, "the recording did not grow");
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn ctrl_c_finishes_the_file_and_sigkill_keeps_finished_chunks() {
    let dir = tempfile::tempdir().unwrap();
    let (run, endpoint) = (run_id("rec"), free_endpoint());
    let _live = live(&run, &endpoint);
    std::thread::sleep(Duration::from_millis(500));
    // Ctrl-C: summary and indexes written.
    let finished = dir.path().join("finished.mcap");
    let mut rec = recorder(&run, &endpoint, &finished);
    wait_for_size(&finished, 100_000);
    assert!(
        Command::new("kill")
            .args(["-INT", &rec.id().to_string()])
            .status()
            .unwrap()
            .success()
    );
    assert!(rec.wait().unwrap().success());
    let read = python_read(&finished, false);
    let frames = read["counts"][format!("lida/{run}/environment/frame")]
        .as_u64()
        .unwrap();
    assert!(frames > 10, "{read}");
    // SIGKILL: no summary, but every finished chunk reads back with valid CRCs.
    let killed = dir.path().join("killed.mcap");
    let mut rec = recorder(&run, &endpoint, &killed);
    wait_for_size(&killed, 300_000);
    rec.kill().unwrap();
    rec.wait().unwrap();
    let read = python_read(&killed, true);
    let total: u64 = read["counts"]
        .as_object()
        .unwrap()
        .values()
        .map(|v| v.as_u64().unwrap())
        .sum();
    assert!(
        total > 100,
        "messages of finished chunks are readable: {read}"
    );
}

#[test]
fn replay_republishes_a_recording_under_a_new_run_id() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("run.mcap");
    let out = lida()
        .args([
            "run", "--seed", "1", "--trials", "2", "--steps", "70", "--record",
        ])
        .arg(&file)
        .output()
        .unwrap();
    assert!(out.status.success());
    let (run, endpoint) = (run_id("replay"), free_endpoint());
    let mut replay = lida()
        .args([
            "replay",
            "--speed",
            "0",
            "--delay-ms",
            "3000",
            "--run-id",
            &run,
            "--listen",
            &endpoint,
        ])
        .arg(&file)
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Join while the replay waits for subscribers.
    let deadline = Instant::now() + Duration::from_secs(30);
    let echo = loop {
        let child = lida()
            .args([
                "topic",
                "echo",
                &format!("lida/{run}/sms/output"),
                "--count",
                "142",
                "--connect",
                &endpoint,
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(300));
        let mut child = child;
        if child.try_wait().unwrap().is_none() {
            break child;
        }
        assert!(
            Instant::now() < deadline,
            "could not subscribe to the replay"
        );
    };
    let out = echo.wait_with_output().unwrap();
    replay.wait().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 142, "every SMS output is republished");
    for line in lines {
        let (key, json) = line.split_once(' ').unwrap();
        assert_eq!(key, format!("lida/{run}/sms/output"));
        let v: serde_json::Value = serde_json::from_str(json).unwrap();
        assert_eq!(
            v["stamp"]["run_id"],
            run.as_str(),
            "stamps carry the new run id"
        );
    }
}

#[test]
fn a_recorder_killed_mid_run_lets_the_run_finish_and_fails_the_launch_saying_data_is_lost() {
    let dir = tempfile::tempdir().unwrap();
    let args = ["--seed", "5", "--trials", "2", "--steps", "2500", "--json"];
    let expect = ok(lida().arg("run").args(args).output().unwrap(), "lida run");
    let (run, file) = (run_id("deadrec"), dir.path().join("run.mcap"));
    let launch = lida()
        .env("RUST_LOG", "warn")
        .arg("launch")
        .args(args)
        .args(["--run-id", &run, "--record"])
        .arg(&file)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The recorder is the child whose command line records this run; kill it once it writes
    // chunks (the file holds more than its metadata: the run is under way).
    let deadline = Instant::now() + Duration::from_secs(30);
    let recorder = loop {
        let found = processes_of(&run).into_iter().find(|pid| {
            std::fs::read(format!("/proc/{pid}/cmdline"))
                .is_ok_and(|c| String::from_utf8_lossy(&c).contains("\0record\0"))
        });
        if let Some(pid) = found
            && std::fs::metadata(&file).is_ok_and(|m| m.len() > 16 * 1024)
        {
            break pid;
        }
        assert!(Instant::now() < deadline, "no recorder of {run} appeared");
        std::thread::sleep(Duration::from_millis(20));
    };
    std::thread::sleep(Duration::from_millis(200));
    Command::new("kill")
        .args(["-KILL", &recorder.to_string()])
        .status()
        .unwrap();
    let out = launch.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    let json = |s: &[u8]| serde_json::from_slice::<serde_json::Value>(s).unwrap();
    assert_eq!(
        json(&out.stdout),
        json(expect.as_bytes()),
        "the run went on to the same end"
    );
    // Data is lost: the launch says so and fails, after the run's report.
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("the recorder died during the run")
            && stderr.contains("misses the rest of it"),
        "{stderr}"
    );
    assert_no_orphans(&run);
}

#[test]
fn a_recorder_that_cannot_create_its_file_fails_the_launch_and_says_why() {
    let run = run_id("nofile");
    let out = lida()
        .args(["launch", "--trials", "1", "--steps", "20", "--run-id", &run])
        .args(["--record", "/nonexistent-dir/run.mcap"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("cannot create /nonexistent-dir/run.mcap: No such file or directory")
            && stderr.contains("the recorder exited before the run started"),
        "{stderr}"
    );
    // The cause once, not twice.
    assert_eq!(
        stderr.matches("No such file or directory").count(),
        1,
        "{stderr}"
    );
    assert_no_orphans(&run);
}
