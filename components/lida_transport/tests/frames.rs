//! Tests of `lida_transport::frames` over real iceoryx2 shared memory.
//!
//! Every test uses a fresh run id. Tests that create iceoryx2 resources hold `IOX_LOCK`, so the
//! file listings of `/dev/shm` and the iceoryx2 root path compared by the leftover tests are not
//! disturbed by the other tests of this binary.

use std::collections::BTreeSet;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use iceoryx2::config::Config;
use iceoryx2::node::{Node, NodeState, NodeView};
use iceoryx2::prelude::{CallbackProgression, ipc_threadsafe};
use lida_transport::frames::{
    FLAG_CLOSING, FLAG_CYCLE, FrameError, FramePublisher, FrameSubscriber, MAX_BOXES, MAX_RANGES,
    RawFrame, SUBSCRIBER_BUFFER, WIRE_SIZE, cleanup_stale, ready_event_name, service_name,
};

/// Environment variable that makes `child_publisher_entry` act as the publisher process.
const CHILD_ENV: &str = "LIDA_FRAMES_TEST_CHILD_RUN";
/// iceoryx2 0.10's root path on Linux (a compile-time constant).
const IOX_ROOT: &str = "/tmp/iceoryx2";

static IOX_LOCK: Mutex<()> = Mutex::new(());

fn iox_lock() -> MutexGuard<'static, ()> {
    IOX_LOCK.lock().unwrap_or_else(|p| p.into_inner())
}

fn run_id(tag: &str) -> String {
    static COUNTER: AtomicU32 = AtomicU32::new(0);
    let nanos = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    format!(
        "test-{tag}-{}-{}-{nanos}",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    )
}

fn sample_frame(i: u32) -> RawFrame {
    let mut f = RawFrame::zeroed();
    f.trial = 7;
    f.step = i;
    f.substep = i % 4;
    f.flags = if i % 4 == 3 { FLAG_CYCLE } else { 0 };
    f.virtual_ns = u64::from(i) * 16_666_667;
    f.bits = 0xDEAD_BEEF_0000_0000 | u64::from(i);
    f.robot = [1.5, -2.25, std::f64::consts::FRAC_PI_3];
    f.box_count = 3;
    f.sensor_count = 8;
    for (k, b) in f.boxes.iter_mut().enumerate().take(3) {
        *b = [k as f64, -(k as f64), 0.125 * k as f64];
    }
    for (k, r) in f.ranges.iter_mut().enumerate().take(8) {
        *r = if k % 3 == 0 { f64::NAN } else { 0.1 * k as f64 };
    }
    f
}

/// All files (not directories) under `dir`, recursively; empty if it does not exist.
fn files_under(dir: &Path) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            match e.file_type() {
                Ok(t) if t.is_dir() => stack.push(p),
                Ok(_) => {
                    out.insert(p.display().to_string());
                }
                Err(_) => {}
            }
        }
    }
    out
}

/// Cleans dead nodes and creates iceoryx2's one persistent, run-independent file (the global
/// management segment `/dev/shm/iox2_*_node.<version>.global_mgmt`, created by the first node
/// ever and kept by design), so that a listing taken afterwards is a fair "before".
fn settle() {
    cleanup_stale().expect("cleanup");
    drop(FramePublisher::create(&run_id("warmup")).expect("warm-up publisher"));
}

fn iox_files() -> BTreeSet<String> {
    let mut all = files_under(Path::new("/dev/shm"));
    all.extend(files_under(Path::new(IOX_ROOT)));
    all
}

/// Names of the iceoryx2 nodes alive or dead, with their state.
fn nodes_named(name: &str) -> Vec<&'static str> {
    let config = Config::default();
    let mut found = Vec::new();
    Node::<ipc_threadsafe::Service>::list(&config, |state| {
        let (label, details) = match &state {
            NodeState::Alive(v) => ("alive", v.details().clone()),
            NodeState::Dead(v) => ("dead", v.details().clone()),
            _ => return CallbackProgression::Continue,
        };
        if details.is_some_and(|d| d.name().as_str() == name) {
            found.push(label);
        }
        CallbackProgression::Continue
    })
    .expect("list iceoryx2 nodes");
    found
}

#[test]
fn bytes_round_trip() {
    let f = sample_frame(12345);
    let mut g = f;
    g.flags |= FLAG_CLOSING;
    g.box_count = MAX_BOXES as u32;
    g.sensor_count = MAX_RANGES as u32;
    g.ranges[MAX_RANGES - 1] = -0.0;
    g.boxes[MAX_BOXES - 1] = [f64::INFINITY, f64::MIN_POSITIVE, 1e300];
    for frame in [f, g, RawFrame::zeroed()] {
        let bytes = frame.to_bytes();
        assert_eq!(bytes.len(), WIRE_SIZE);
        assert_eq!(&bytes[0..4], b"LIDF");
        assert_eq!(
            u32::from_le_bytes(bytes[8..12].try_into().unwrap()),
            frame.trial
        );
        assert_eq!(
            u32::from_le_bytes(bytes[12..16].try_into().unwrap()),
            frame.step
        );
        let back = RawFrame::from_bytes(&bytes).expect("decode");
        // bit equality (PartialEq fails on NaN by design)
        assert_eq!(back.to_bytes(), bytes);
        assert_eq!(back.step, frame.step);
        assert_eq!(back.bits, frame.bits);
        assert_eq!(back.robot, frame.robot);
        assert_eq!(back.boxes, frame.boxes);
        for (a, b) in back.ranges.iter().zip(frame.ranges.iter()) {
            assert_eq!(a.to_bits(), b.to_bits());
        }
    }
    assert!(RawFrame::from_bytes(&g.to_bytes()).unwrap().ranges[0].is_nan());
    assert_eq!(
        RawFrame::zeroed(),
        RawFrame::from_bytes(&RawFrame::zeroed().to_bytes()).unwrap()
    );
}

#[test]
fn from_bytes_rejects_garbage() {
    let good = sample_frame(1).to_bytes();
    // short, empty, long
    for b in [&good[..0], &good[..7], &good[..WIRE_SIZE - 1]] {
        assert!(matches!(
            RawFrame::from_bytes(b),
            Err(FrameError::Decode(_))
        ));
    }
    let mut long = good.clone();
    long.push(0);
    assert!(RawFrame::from_bytes(&long).is_err());
    // pseudo-random garbage of every length up to 2 × WIRE_SIZE: an error, never a panic
    let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
    for len in 0..2 * WIRE_SIZE {
        let garbage: Vec<u8> = (0..len)
            .map(|_| {
                x = x.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
                (x >> 56) as u8
            })
            .collect();
        assert!(RawFrame::from_bytes(&garbage).is_err(), "len {len}");
    }
    // right length, wrong magic / version / counts
    let mut bad = good.clone();
    bad[0] = b'X';
    assert!(RawFrame::from_bytes(&bad).is_err());
    let mut bad = good.clone();
    bad[4] = 2;
    assert!(RawFrame::from_bytes(&bad).is_err());
    let mut f = sample_frame(1);
    f.box_count = MAX_BOXES as u32 + 1;
    let err = RawFrame::from_bytes(&f.to_bytes()).unwrap_err();
    assert!(err.to_string().contains("box_count"), "{err}");
    let mut f = sample_frame(1);
    f.sensor_count = MAX_RANGES as u32 + 1;
    assert!(RawFrame::from_bytes(&f.to_bytes()).is_err());
}

#[test]
fn names_and_bad_run_ids() {
    assert_eq!(service_name("r1"), "lida/r1/environment/frames");
    assert_eq!(ready_event_name("r1"), "lida/r1/environment/frames-ready");
    // The one rule of `keys::check_run_id`: the Zenoh key characters too, and a length limit.
    let long = "x".repeat(lida_transport::keys::MAX_RUN_ID_LEN + 1);
    for bad in [
        "",
        "a/b",
        "with space",
        "é",
        "a*b",
        "x$",
        "q?",
        "h#",
        "@v",
        &long,
    ] {
        let err = FramePublisher::create(bad).unwrap_err();
        assert!(matches!(err, FrameError::InvalidRunId { .. }), "{err}");
        assert!(FrameSubscriber::open(bad).is_err());
    }
}

#[test]
fn twenty_thousand_frames_in_order_with_a_slow_subscriber() {
    const N: u32 = 20_000;
    let _guard = iox_lock();
    let run = run_id("lockstep");

    let publisher = FramePublisher::create(&run).expect("publisher");
    assert_eq!(publisher.subscriber_count(), 0);
    assert_eq!(publisher.service(), service_name(&run));

    let sub_run = run.clone();
    let reader = std::thread::spawn(move || {
        let subscriber = FrameSubscriber::open(&sub_run).expect("subscriber");
        assert_eq!(subscriber.publisher_count(), 1);
        let mut received = 0u32;
        while received < N {
            let frame = subscriber
                .receive_timeout(Duration::from_secs(10))
                .expect("receive")
                .unwrap_or_else(|| panic!("timed out after {received} frames"));
            assert_eq!(frame.step, received, "frames out of order or lost");
            assert_eq!(frame.bits, sample_frame(received).bits);
            received += 1;
            if received.is_multiple_of(1000) {
                // slower than the publisher: its buffer of 4096 fills up and it must block
                std::thread::sleep(Duration::from_millis(30));
            }
        }
        // nothing extra
        assert!(subscriber.try_receive().expect("try_receive").is_none());
        received
    });

    publisher
        .wait_for_subscribers(1, Duration::from_secs(10))
        .expect("subscriber connects");
    let start = Instant::now();
    let mut longest = Duration::ZERO;
    for i in 0..N {
        let t = Instant::now();
        publisher.publish(&sample_frame(i)).expect("publish");
        longest = longest.max(t.elapsed());
    }
    let total = start.elapsed();
    assert_eq!(reader.join().expect("reader thread"), N);
    eprintln!("published {N} frames in {total:?}; longest publish {longest:?}");
    assert!(
        longest >= Duration::from_millis(5),
        "the publisher never blocked on a full buffer (longest publish {longest:?})"
    );
}

#[test]
fn receive_timeout_times_out_and_wait_for_subscribers_errs() {
    let _guard = iox_lock();
    let run = run_id("timeout");
    let mut subscriber = FrameSubscriber::open(&run).expect("subscriber first");
    // no polling phase: the wake-up below must come from the frames-ready event
    subscriber.set_spin(Duration::ZERO);
    assert_eq!(subscriber.publisher_count(), 0);
    let t = Instant::now();
    assert!(
        subscriber
            .receive_timeout(Duration::from_millis(100))
            .unwrap()
            .is_none()
    );
    let waited = t.elapsed();
    assert!(waited >= Duration::from_millis(100) && waited < Duration::from_secs(2));

    let publisher = FramePublisher::create(&run).expect("publisher after subscriber");
    publisher
        .wait_for_subscribers(1, Duration::from_secs(1))
        .unwrap();
    let err = publisher
        .wait_for_subscribers(2, Duration::from_millis(50))
        .unwrap_err();
    assert!(
        matches!(err, FrameError::NoSubscribers { found: 1, .. }),
        "{err}"
    );
    assert!(err.to_string().contains(&run), "{err}");

    // a second publisher for the same run is refused (one environment per run)
    let err = FramePublisher::create(&run).unwrap_err();
    assert!(err.to_string().contains(&service_name(&run)), "{err}");

    // a frame published from another thread wakes a waiting receiver
    let handle = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(50));
        publisher.publish(&sample_frame(42)).unwrap();
        publisher
    });
    let frame = subscriber
        .receive_timeout(Duration::from_secs(5))
        .unwrap()
        .expect("frame");
    assert_eq!(frame.step, 42);
    drop(handle.join().unwrap());
}

#[test]
fn a_subscriber_that_never_reads_blocks_then_fails_the_publisher() {
    let _guard = iox_lock();
    let run = run_id("stuck");
    let timeout = Duration::from_millis(200);
    let publisher = FramePublisher::create_with_block_timeout(&run, timeout).expect("publisher");
    let subscriber = FrameSubscriber::open(&run).expect("subscriber");
    publisher
        .wait_for_subscribers(1, Duration::from_secs(5))
        .unwrap();
    // the buffer takes SUBSCRIBER_BUFFER frames without blocking
    for i in 0..SUBSCRIBER_BUFFER as u32 {
        publisher
            .publish(&sample_frame(i))
            .expect("fits in the buffer");
    }
    let t = Instant::now();
    let err = publisher.publish(&sample_frame(99_999)).unwrap_err();
    let waited = t.elapsed();
    assert!(matches!(err, FrameError::Backpressure { .. }), "{err}");
    assert!(err.to_string().contains(&service_name(&run)), "{err}");
    assert!(waited >= timeout, "gave up after {waited:?}");
    // nothing was dropped before the failure: the oldest frame is still the first
    let first = subscriber.try_receive().unwrap().expect("frame 0");
    assert_eq!(first.step, 0);
    // once there is room again, publishing works
    publisher.publish(&sample_frame(4096)).expect("room again");
}

#[test]
fn buffered_frames_survive_the_publishers_drop_once_connected() {
    let _guard = iox_lock();
    let run = run_id("linger");
    let subscriber = FrameSubscriber::open(&run).expect("subscriber");
    let publisher = FramePublisher::create(&run).expect("publisher");
    publisher
        .wait_for_subscribers(1, Duration::from_secs(5))
        .unwrap();
    // the subscriber connects to the publisher in its first receive after the publisher appeared
    assert!(subscriber.try_receive().unwrap().is_none());
    for i in 0..5 {
        publisher.publish(&sample_frame(i)).unwrap();
    }
    let mut closing = sample_frame(5);
    closing.flags |= FLAG_CLOSING;
    publisher.publish(&closing).unwrap();
    drop(publisher);
    let mut steps = Vec::new();
    while let Some(f) = subscriber
        .receive_timeout(Duration::from_millis(200))
        .unwrap()
    {
        steps.push(f.step);
        if f.flags & FLAG_CLOSING != 0 {
            break;
        }
    }
    assert_eq!(steps, vec![0, 1, 2, 3, 4, 5]);
    assert_eq!(subscriber.publisher_count(), 0);
}

#[test]
fn nothing_left_behind_after_drop() {
    let _guard = iox_lock();
    settle();
    let run = run_id("leftovers");
    let before = iox_files();
    {
        let publisher = FramePublisher::create(&run).expect("publisher");
        let subscriber = FrameSubscriber::open(&run).expect("subscriber");
        publisher
            .wait_for_subscribers(1, Duration::from_secs(5))
            .unwrap();
        for i in 0..10 {
            publisher.publish(&sample_frame(i)).unwrap();
        }
        for i in 0..10 {
            let f = subscriber
                .receive_timeout(Duration::from_secs(5))
                .unwrap()
                .unwrap();
            assert_eq!(f.step, i);
        }
        let during = iox_files();
        let created: Vec<_> = during.difference(&before).collect();
        eprintln!("iceoryx2 files of one run ({}):", created.len());
        for f in &created {
            eprintln!("  {f}");
        }
        assert!(!created.is_empty(), "expected iceoryx2 to create files");
        assert!(
            created.iter().any(|f| f.starts_with("/dev/shm/")),
            "expected shared memory under /dev/shm"
        );
        // Dropped in either order; here the publisher first.
        drop(publisher);
        drop(subscriber);
    }
    let after = iox_files();
    let left: Vec<_> = after.difference(&before).collect();
    assert!(left.is_empty(), "left behind: {left:?}");
    assert_eq!(after.len(), before.len(), "file count changed");
    assert!(
        !after.iter().any(|f| f.contains(&run)),
        "a file still names the run id"
    );
}

/// Not a test of its own: when `CHILD_ENV` is set (by `killed_publisher_is_cleaned_up`) this
/// process becomes a frame publisher that reports READY and then waits to be killed.
#[test]
fn child_publisher_entry() {
    let Ok(run) = std::env::var(CHILD_ENV) else {
        return;
    };
    let publisher = FramePublisher::create(&run).expect("child publisher");
    publisher.publish(&sample_frame(0)).expect("child publish");
    // libtest may print "test child_publisher_entry ... " on the same line
    println!("\nLIDA_CHILD_READY");
    use std::io::Write;
    std::io::stdout().flush().ok();
    std::thread::sleep(Duration::from_secs(60));
    drop(publisher);
}

/// Kills the child if the test fails before it does.
struct KillOnDrop(Child);

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        if let Ok(None) = self.0.try_wait() {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
}

#[test]
fn killed_publisher_is_cleaned_up() {
    let _guard = iox_lock();
    settle();
    let run = run_id("kill9");
    let node_name = format!("lida-frames-pub-{run}");
    let before = iox_files();

    let mut child = KillOnDrop(
        Command::new(std::env::current_exe().expect("current exe"))
            .args([
                "--exact",
                "child_publisher_entry",
                "--nocapture",
                "--test-threads=1",
            ])
            .env(CHILD_ENV, &run)
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("spawn child publisher"),
    );
    let stdout = child.0.stdout.take().expect("child stdout");
    let mut ready = false;
    for line in BufReader::new(stdout).lines() {
        let line = line.expect("read child stdout");
        if line.contains("LIDA_CHILD_READY") {
            ready = true;
            break;
        }
    }
    assert!(ready, "child publisher did not start");
    assert_eq!(nodes_named(&node_name), vec!["alive"]);

    // while the child lives, a second publisher for the run is refused
    assert!(FramePublisher::create(&run).is_err());

    child.0.kill().expect("SIGKILL the child"); // SIGKILL on unix
    child.0.wait().expect("reap the child");
    assert_eq!(nodes_named(&node_name), vec!["dead"]);
    assert!(
        iox_files().difference(&before).count() > 0,
        "the killed child left nothing behind?"
    );

    let removed = cleanup_stale().expect("cleanup after kill -9");
    assert!(removed >= 1, "cleanup_stale removed {removed} nodes");
    assert!(nodes_named(&node_name).is_empty());

    {
        let publisher = FramePublisher::create(&run).expect("new publisher for the same run");
        let subscriber = FrameSubscriber::open(&run).expect("subscriber");
        publisher
            .wait_for_subscribers(1, Duration::from_secs(5))
            .unwrap();
        assert_eq!(publisher.subscriber_count(), 1);
        publisher.publish(&sample_frame(9)).unwrap();
        let f = subscriber
            .receive_timeout(Duration::from_secs(5))
            .unwrap()
            .expect("frame after restart");
        assert_eq!(f.step, 9);
    }
    let after = iox_files();
    let left: Vec<_> = after.difference(&before).collect();
    assert!(
        left.is_empty(),
        "left behind after kill -9 and cleanup: {left:?}"
    );
}

#[test]
fn a_polling_subscriber_gets_every_frame_without_a_listener() {
    let _guard = iox_lock();
    let run = run_id("polling");
    let waker = FrameSubscriber::open(&run).unwrap();
    let poller = FrameSubscriber::open_polling(&run).unwrap();
    let publisher = FramePublisher::create(&run).unwrap();
    publisher
        .wait_for_subscribers(2, Duration::from_secs(5))
        .unwrap();
    for i in 0..100 {
        publisher.publish(&sample_frame(i)).unwrap();
    }
    for i in 0..100 {
        // Compared as bytes: frames hold NaN ranges.
        let expected = Some(sample_frame(i).to_bytes());
        assert_eq!(waker.try_receive().unwrap().map(|f| f.to_bytes()), expected);
        assert_eq!(
            poller.try_receive().unwrap().map(|f| f.to_bytes()),
            expected
        );
    }
    // Nothing more: receive_timeout of a polling subscriber sleeps until its timeout.
    let t = Instant::now();
    assert!(
        poller
            .receive_timeout(Duration::from_millis(30))
            .unwrap()
            .is_none()
    );
    assert!(t.elapsed() >= Duration::from_millis(30));
    publisher.publish(&sample_frame(7)).unwrap();
    assert_eq!(
        poller
            .receive_timeout(Duration::from_secs(1))
            .unwrap()
            .map(|f| f.to_bytes()),
        Some(sample_frame(7).to_bytes())
    );
}
