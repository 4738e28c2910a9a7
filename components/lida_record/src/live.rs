//! Recording a live run: a loop that wakes on a timer and drains whatever arrived, from the
//! bus (`(key, payload)` pairs a subscription hands over a channel), from the ports that travel
//! over shared memory and from the frame stream, into a [`Recorder`]. Where the messages come
//! from is the caller's (Zenoh and iceoryx2 stay out of this crate): the sources are a channel
//! and two small traits.
//!
//! The loop ends when asked to, when the bus closes, or when the run is over: after the
//! environment's report, messages of the last cycle may still be on their way from other
//! publishers (no order holds across publishers), so it drains until the bus has been quiet
//! for [`QUIET_AFTER_REPORT`].

use crate::recorder::{RecordError, Recorder};
use crate::route::Route;
use lida_core::{SensorFrame, Stamped, SubstepFrame};
use lida_graph::PortRef;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, TryRecvError};
use std::time::{Duration, Instant};

/// How often the loop drains what arrived. A blocking receive would wake the recorder ~11
/// times a cycle, on cores the run needs.
pub const DRAIN_PERIOD: Duration = Duration::from_millis(5);
/// How long the bus must be quiet after the report before the recording ends.
pub const QUIET_AFTER_REPORT: Duration = Duration::from_millis(300);

/// A source failed (its transport's error, as text).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct SourceError(pub String);

/// A live recording failed.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    /// The file could not be written.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// A source of messages failed.
    #[error(transparent)]
    Source(#[from] SourceError),
}

/// Ports read outside the bus (the run's shared memory).
pub trait PortSource {
    /// Hands every message waiting to `each` with the index of its port (in the list given to
    /// [`LiveRecorder::with_ports`]); returns how many there were.
    fn drain(&mut self, each: &mut dyn FnMut(usize, &[u8])) -> Result<usize, SourceError>;
}

/// One frame of the run's frame stream.
#[derive(Clone, Debug, PartialEq)]
pub enum LiveFrame {
    /// A physics substep.
    Substep(Stamped<SubstepFrame>),
    /// The cycle's sensory frame, with the JSON the environment publishes of it.
    Cycle(Stamped<SensorFrame>, Vec<u8>),
}

/// The frame stream read outside the bus (the run's shared memory).
pub trait FrameSource {
    /// The next frame waiting, if any.
    fn try_next(&mut self) -> Result<Option<LiveFrame>, SourceError>;
}

/// Decodes a substep frame in its transport's raw form (the bytes on the bus when frames
/// travel over Zenoh).
pub type RawSubsteps = Box<dyn FnMut(&[u8]) -> Result<Stamped<SubstepFrame>, SourceError>>;

/// Where the recording stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    /// The run goes on.
    Running,
    /// The report is in; the bus has been quiet since `quiet_since`.
    Reported { quiet_since: Instant },
    /// Finished: asked to stop, the bus closed, or quiet long enough after the report.
    Done,
}

/// The ports read outside the bus: the source and each port's key and route.
struct OffBusPorts {
    source: Box<dyn PortSource>,
    keys: Vec<(String, Route)>,
}

/// A live run's recorder: its sources and the file.
pub struct LiveRecorder {
    recorder: Recorder,
    bus: Receiver<(String, Vec<u8>)>,
    ports: Option<OffBusPorts>,
    frames: Option<Box<dyn FrameSource>>,
    raw_substeps: Option<RawSubsteps>,
    phase: Phase,
    /// The run's start said free-run, and the recording says so.
    marked_free_run: bool,
    /// Told the trial of each rewind once the recording has dropped the part rewound.
    rewound: Option<Box<dyn FnMut(u32)>>,
}

impl LiveRecorder {
    /// Records what arrives on `bus` (keys of any run: only the recorder's run's are written,
    /// and not its control keys) into `recorder`.
    pub fn new(recorder: Recorder, bus: Receiver<(String, Vec<u8>)>) -> Self {
        Self {
            recorder,
            bus,
            ports: None,
            frames: None,
            raw_substeps: None,
            phase: Phase::Running,
            marked_free_run: false,
            rewound: None,
        }
    }

    /// Calls `ack` with the trial of each rewind once everything the dead run left in shared
    /// memory is written and the part rewound dropped: `lida launch` waits for it before it
    /// cleans up the dead nodes' shared memory (which would take their unread messages with
    /// it) and starts the new ones.
    pub fn with_rewind_ack(mut self, ack: Box<dyn FnMut(u32)>) -> Self {
        self.rewound = Some(ack);
        self
    }

    /// Also records `ports`, read from `source` (message `i` of the source is on `ports[i]`).
    pub fn with_ports(mut self, source: Box<dyn PortSource>, ports: &[PortRef]) -> Self {
        let routes = self.recorder.routes();
        let keys = ports
            .iter()
            .map(|p| {
                let key = routes.key(&p.component, &p.port);
                let route = routes.route(&key);
                (key, route)
            })
            .collect();
        self.ports = Some(OffBusPorts { source, keys });
        self
    }

    /// Also records the frames of `source`.
    pub fn with_frames(mut self, source: Box<dyn FrameSource>) -> Self {
        self.frames = Some(source);
        self
    }

    /// Substep frames on the bus may be raw: `decode` reads them (without it, only JSON
    /// substep frames are recorded).
    pub fn with_raw_substeps(mut self, decode: RawSubsteps) -> Self {
        self.raw_substeps = Some(decode);
        self
    }

    /// Drains every source on a timer until `stop` is set, the bus closes or the run is over
    /// (see the module's doc); `drained(n)` hears how many messages each drain found. Finishes
    /// the file and returns its message count.
    pub fn run(
        mut self,
        stop: &AtomicBool,
        drained: &mut dyn FnMut(usize),
    ) -> Result<u64, LiveError> {
        while self.phase != Phase::Done && !stop.load(Ordering::Relaxed) {
            std::thread::sleep(DRAIN_PERIOD);
            let n = self.drain()?;
            drained(n);
            self.advance(n, Instant::now());
        }
        Ok(self.recorder.finish()?)
    }

    /// One drain of every source; returns how many messages it found on the bus and the
    /// ports. The frames are written but not counted: the quiet rule and the priority's
    /// thresholds (`lida record --priority`) count the messages of the component graph.
    pub fn drain(&mut self) -> Result<usize, LiveError> {
        let drained = self.drain_bus()? + self.drain_ports()?;
        self.drain_frames()?;
        Ok(drained)
    }

    /// The report is in.
    fn reported(&mut self) {
        if self.phase == Phase::Running {
            self.phase = Phase::Reported {
                quiet_since: Instant::now(),
            };
        }
    }

    /// The phase after a drain that found `drained` messages, at `now`.
    fn advance(&mut self, drained: usize, now: Instant) {
        self.phase = match self.phase {
            Phase::Reported { .. } if drained > 0 => Phase::Reported { quiet_since: now },
            Phase::Reported { quiet_since } if now - quiet_since >= QUIET_AFTER_REPORT => {
                Phase::Done
            }
            phase => phase,
        };
    }

    fn drain_bus(&mut self) -> Result<usize, LiveError> {
        let mut drained = 0;
        loop {
            match self.bus.try_recv() {
                Ok((key, payload)) => {
                    drained += 1;
                    self.write_bus(&key, &payload)?;
                }
                Err(TryRecvError::Empty) => return Ok(drained),
                Err(TryRecvError::Disconnected) => {
                    // The subscription is gone: finish the file with what came.
                    self.phase = Phase::Done;
                    return Ok(drained);
                }
            }
        }
    }

    fn write_bus(&mut self, key: &str, payload: &[u8]) -> Result<(), LiveError> {
        let route = self.recorder.routes().route(key);
        match route {
            Route::Control if key.ends_with("/control/start") => self.on_start(payload),
            Route::Control | Route::Foreign => Ok(()),
            Route::Rewind => self.rewind(key, payload),
            Route::Substeps => self.write_substeps(key, payload),
            _ => self.write(key, route, payload),
        }
    }

    /// The run's start: a free-run's recording is marked as such (it cannot be verified).
    fn on_start(&mut self, payload: &[u8]) -> Result<(), LiveError> {
        let Ok(protocol) = serde_json::from_slice::<lida_runtime::Protocol>(payload) else {
            return Ok(());
        };
        match protocol.free_run {
            Some(factor) if !self.marked_free_run => {
                self.marked_free_run = true;
                Ok(self.recorder.mark_free_run(factor)?)
            }
            _ => Ok(()),
        }
    }

    /// A rewind's mark: what the dead run left in shared memory is drained first (the
    /// launcher marks the rewind once its nodes are gone, and cleans up their shared memory and
    /// starts the new ones only once the recorder acknowledges it), then the recording drops
    /// the part rewound.
    fn rewind(&mut self, key: &str, payload: &[u8]) -> Result<(), LiveError> {
        let mark = match serde_json::from_slice::<crate::hold::RewindMark>(payload) {
            Ok(mark) => mark,
            Err(e) => {
                tracing::warn!("{key}: not a rewind mark, not recorded: {e}");
                return Ok(());
            }
        };
        while self.drain_ports()? > 0 {}
        self.drain_frames()?;
        self.recorder.rewind(key, mark.trial, payload)?;
        if let Some(ack) = &mut self.rewound {
            ack(mark.trial);
        }
        Ok(())
    }

    fn write(&mut self, key: &str, route: Route, payload: &[u8]) -> Result<(), LiveError> {
        self.recorder.write_routed(key, route, None, payload)?;
        if route == Route::Report {
            self.reported();
        }
        Ok(())
    }

    /// Substep frames on the bus: raw frames are recorded as JSON like every message; JSON
    /// ones (a replay republishes them so) as they are.
    fn write_substeps(&mut self, key: &str, payload: &[u8]) -> Result<(), LiveError> {
        let raw = match &mut self.raw_substeps {
            Some(decode) => decode(payload),
            None => Err(SourceError("no raw substep frames expected".into())),
        };
        match raw {
            Ok(frame) => self.recorder.write_substep(&frame)?,
            Err(_) if serde_json::from_slice::<Stamped<SubstepFrame>>(payload).is_ok() => self
                .recorder
                .write_routed(key, Route::Substeps, None, payload)?,
            Err(e) => tracing::warn!("{key}: not a substep frame, not recorded: {e}"),
        }
        Ok(())
    }

    fn drain_ports(&mut self) -> Result<usize, LiveError> {
        let Some(OffBusPorts { source, keys }) = &mut self.ports else {
            return Ok(0);
        };
        let mut written = Ok(());
        let mut reported = false;
        let recorder = &mut self.recorder;
        let drained = source.drain(&mut |index, payload| {
            let Some((key, route)) = keys.get(index) else {
                tracing::warn!("a message on port #{index}, which the recorder did not ask for");
                return;
            };
            if written.is_ok() {
                written = recorder.write_routed(key, *route, None, payload);
                reported |= *route == Route::Report;
            }
        })?;
        written?;
        if reported {
            self.reported();
        }
        Ok(drained)
    }

    fn drain_frames(&mut self) -> Result<(), LiveError> {
        let Some(frames) = &mut self.frames else {
            return Ok(());
        };
        while let Some(frame) = frames.try_next()? {
            match frame {
                LiveFrame::Substep(frame) => self.recorder.write_substep(&frame)?,
                LiveFrame::Cycle(frame, json) => self.recorder.write_frame(&frame, &json)?,
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::RunInfo;
    use std::collections::BTreeMap;
    use std::sync::mpsc;

    fn substep(step: u32) -> Stamped<SubstepFrame> {
        serde_json::from_value(serde_json::json!({
            "stamp": {"run_id": "r1", "trial": 0, "step": step, "virtual_ns": 1000 * step as u64},
            "body": {
                "substep": 0,
                "robot": {"x": 0.0, "y": 0.0, "heading": 0.0},
                "boxes": [],
            },
        }))
        .unwrap()
    }

    /// One message on port 0, once.
    struct OnePort(bool);

    impl PortSource for OnePort {
        fn drain(&mut self, each: &mut dyn FnMut(usize, &[u8])) -> Result<usize, SourceError> {
            if std::mem::replace(&mut self.0, true) {
                return Ok(0);
            }
            each(
                0,
                br#"{"stamp":{"run_id":"r1","trial":0,"step":0,"virtual_ns":7}}"#,
            );
            // An index the recorder did not ask for: warned about, not recorded.
            each(5, b"{}");
            Ok(2)
        }
    }

    /// Two substep frames, then nothing.
    struct TwoFrames(Vec<Stamped<SubstepFrame>>);

    impl FrameSource for TwoFrames {
        fn try_next(&mut self) -> Result<Option<LiveFrame>, SourceError> {
            Ok(self.0.pop().map(LiveFrame::Substep))
        }
    }

    /// Topic → (messages, schema) of a finished file.
    fn channels(path: &std::path::Path) -> BTreeMap<String, (u64, String)> {
        let inspection = crate::inspect(path).unwrap();
        assert!(inspection.has_summary);
        inspection
            .channels
            .into_iter()
            .map(|c| (c.topic, (c.messages, c.schema)))
            .collect()
    }

    fn recorder(path: &std::path::Path) -> Recorder {
        let info = RunInfo {
            run_id: "r1".into(),
            ..RunInfo::default()
        };
        Recorder::create(path, &info).unwrap()
    }

    #[test]
    fn records_the_runs_keys_from_every_source_and_skips_control_and_other_runs() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("live.mcap");
        let (tx, bus) = mpsc::channel();
        let stamped = br#"{"stamp":{"run_id":"r1","trial":0,"step":0,"virtual_ns":7}}"#;
        let substep_json = serde_json::to_vec(&substep(9)).unwrap();
        for (key, payload) in [
            ("lida/r1/control/start", b"{}".as_slice()),
            ("lida/r1/pam/percept", stamped),
            ("lida/r2/pam/percept", stamped),
            ("not a key", b"\xff"),
            ("lida/r1/environment/substeps", b"RAW"),
            ("lida/r1/environment/substeps", &substep_json),
            ("lida/r1/environment/substeps", b"neither raw nor JSON"),
            ("lida/r1/pam/stats", b"{}"),
            ("lida/r1/somebody/else", b"{}"),
        ] {
            tx.send((key.to_owned(), payload.to_vec())).unwrap();
        }
        // The bus closes: the recording ends with what came.
        drop(tx);
        let situation = lida_graph::PortRef {
            component: "csm".into(),
            port: lida_graph::ports::CSM_SITUATION.name.into(),
        };
        let live = LiveRecorder::new(recorder(&path), bus)
            .with_ports(Box::new(OnePort(false)), &[situation])
            .with_frames(Box::new(TwoFrames(vec![substep(2), substep(1)])))
            .with_raw_substeps(Box::new(|payload| match payload {
                b"RAW" => Ok(substep(3)),
                _ => Err(SourceError("not raw".into())),
            }));
        let mut drains = Vec::new();
        let n = live
            .run(&AtomicBool::new(false), &mut |n| drains.push(n))
            .unwrap();
        // 9 on the bus and 2 on the port source counted; the frames written, not counted.
        assert_eq!(drains, [11]);
        let found = channels(&path);
        let topics: Vec<&str> = found.keys().map(String::as_str).collect();
        assert_eq!(
            topics,
            [
                "lida/r1/csm/situation",
                "lida/r1/environment/substeps",
                "lida/r1/pam/percept",
                "lida/r1/pam/stats",
                "lida/r1/somebody/else",
            ]
        );
        // Raw, JSON and the two shared-memory frames; not the garbage one.
        assert_eq!(found["lida/r1/environment/substeps"].0, 4);
        assert_eq!(found["lida/r1/environment/substeps"].1, "lida.SubstepFrame");
        assert_eq!(found["lida/r1/csm/situation"].1, "lida.Situation");
        assert_eq!(found["lida/r1/pam/stats"].1, "lida.NodeStats");
        assert_eq!(found["lida/r1/somebody/else"].1, "lida.somebody.else");
        assert_eq!(n, 8);
    }

    #[test]
    fn the_recording_ends_once_the_bus_is_quiet_after_the_report() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("reported.mcap");
        let (tx, bus) = mpsc::channel();
        tx.send(("lida/r1/pam/percept".into(), b"{}".to_vec()))
            .unwrap();
        tx.send(("lida/r1/environment/report".into(), b"{}".to_vec()))
            .unwrap();
        let (done, finished) = mpsc::channel();
        let file = path.clone();
        std::thread::spawn(move || {
            let live = LiveRecorder::new(recorder(&file), bus);
            let _ = done.send(live.run(&AtomicBool::new(false), &mut |_| {}));
        });
        // The bus stays open (`tx` lives): only the report ends the recording. A watchdog,
        // not a timing: a recorder that never stops fails here.
        let n = finished
            .recv_timeout(Duration::from_secs(60))
            .expect("the recording ends after the report")
            .unwrap();
        assert_eq!(n, 2);
        assert_eq!(
            channels(&path)["lida/r1/environment/report"].1,
            "lida.RunReport"
        );
        drop(tx);
    }

    #[test]
    fn the_quiet_rule_counts_from_the_last_message_after_the_report() {
        let dir = tempfile::tempdir().unwrap();
        let (_tx, bus) = mpsc::channel();
        let mut live = LiveRecorder::new(recorder(&dir.path().join("q.mcap")), bus);
        let t0 = Instant::now();
        live.advance(3, t0 + QUIET_AFTER_REPORT * 2);
        assert_eq!(
            live.phase,
            Phase::Running,
            "no report yet: quiet does not end it"
        );
        live.reported();
        let Phase::Reported { quiet_since } = live.phase else {
            panic!("{:?}", live.phase)
        };
        live.advance(1, quiet_since + QUIET_AFTER_REPORT);
        assert_eq!(
            live.phase,
            Phase::Reported {
                quiet_since: quiet_since + QUIET_AFTER_REPORT
            },
            "a message after the report restarts the quiet"
        );
        live.advance(0, quiet_since + QUIET_AFTER_REPORT * 3 / 2);
        assert!(matches!(live.phase, Phase::Reported { .. }));
        live.advance(0, quiet_since + QUIET_AFTER_REPORT * 2);
        assert_eq!(live.phase, Phase::Done);
    }
}
