//! The environment node: owns the world and time, and drives the lockstep. For each cycle it
//! senses, publishes the frame, and waits for the SMS's output stamped with that cycle before
//! it applies the command and advances; in lockstep a `Lockstep` state machine does this in the
//! callback that delivers the output (no thread hand-off), in free-run a loop on the wall clock. It accounts the run with the same `ReportBuilder` as
//! the in-process executor, publishes each trial's metrics and, at the end, the run report.

use crate::frames::{FramesMode, cycle_frame, substep_frame};
use crate::message::Message;
use crate::node::{
    Event, NodeError, Presence, Reader, Sink, announce, channel_sink, subscribe_control,
    subscribe_inputs,
};
use crate::wiring::Wiring;
use lida_config::AgentModules;
use lida_core::config::{AgentConfig, WorldConfig};
use lida_core::{SmsCycle, Stamp};
use lida_environment::{TrialMetrics, World};
use lida_graph::{Instance, ports};
use lida_runtime::{Protocol, ReportBuilder};
use lida_transport::frames::FramePublisher;
use lida_transport::{TransportError, encode, keys};
use serde::{Deserialize, Serialize};
use std::sync::{Arc, Mutex, mpsc};
use zenoh::{Session, Wait};

/// The end of a trial (environment/trial).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialEnd {
    /// The trial's closing cycle.
    pub stamp: Stamp,
    /// The world's metrics for the trial.
    pub metrics: TrialMetrics,
}

/// Where the raw frames go.
enum FrameSink<'a> {
    /// iceoryx2 shared memory: substep frames and the cycle frame.
    Shm(Box<FramePublisher>),
    /// Zenoh: substep frames as `RawFrame` bytes on `environment/substeps`.
    Zenoh(zenoh::pubsub::Publisher<'a>),
}

impl FrameSink<'_> {
    fn raw(&self, frame: &lida_transport::frames::RawFrame) -> Result<(), NodeError> {
        match self {
            FrameSink::Shm(p) => p.publish(frame).map_err(|e| NodeError::Publish {
                key: p.service().to_owned(),
                reason: e.to_string(),
            }),
            FrameSink::Zenoh(p) => Publishers::put(p, frame.to_bytes()),
        }
    }
}

struct Publishers<'a> {
    run: String,
    frames: FrameSink<'a>,
    frame: zenoh::pubsub::Publisher<'a>,
    trial: zenoh::pubsub::Publisher<'a>,
    report: zenoh::pubsub::Publisher<'a>,
}

impl Publishers<'_> {
    /// Senses the world and publishes the cycle frame: over shared memory when that is the
    /// frame path, and always on Zenoh (`environment/frame`) for every other listener.
    fn sense_and_publish(&self, world: &mut World, stamp: &Stamp) -> Result<(), NodeError> {
        let frame = world.sense(stamp.clone());
        if matches!(self.frames, FrameSink::Shm(_)) {
            self.frames.raw(&cycle_frame(&frame))?;
        }
        Self::put(&self.frame, encode(&frame))
    }

    /// Publishes the end of a trial and closes it in the report.
    fn end_trial(
        &self,
        world: &World,
        stamp: Stamp,
        report: &mut ReportBuilder,
    ) -> Result<(), NodeError> {
        let end = TrialEnd {
            stamp,
            metrics: world.metrics(),
        };
        Self::put(&self.trial, encode(&end))?;
        report.end_trial(end.stamp.trial, end.metrics);
        Ok(())
    }

    fn put(publisher: &zenoh::pubsub::Publisher<'_>, payload: Vec<u8>) -> Result<(), NodeError> {
        publisher
            .put(payload)
            .wait()
            .map_err(|e| NodeError::Publish {
                key: publisher.key_expr().to_string(),
                reason: e.to_string(),
            })
    }
}

fn publisher(
    session: &Session,
    run: &str,
    name: &str,
    port: &ports::PortSpec,
) -> Result<zenoh::pubsub::Publisher<'static>, TransportError> {
    let key = keys::data(run, name, port.name);
    session
        .declare_publisher(key.clone())
        .express(true)
        // Lockstep cannot lose a message, and a recorder must not: wait, never drop.
        .congestion_control(zenoh::qos::CongestionControl::Block)
        .wait()
        .map_err(|e| TransportError::declare("publisher", &key, e))
}

/// Runs the environment node until the launcher stops the run.
pub fn run_environment(
    session: &Session,
    run: &str,
    instance: &Instance,
    agent: &AgentConfig,
    world: &WorldConfig,
    wiring: &Wiring,
) -> Result<(), NodeError> {
    let name = instance.name.as_str();
    let (tx, rx) = mpsc::channel();
    let _control = subscribe_control(session, run, tx.clone())?;
    // Lockstep steps the world in the callback that delivers the SMS's output: no thread
    // hand-off on the critical path. Until the driver exists (and in free-run) outputs go to
    // this thread's channel.
    let driver: Arc<Mutex<Option<Lockstep>>> = Arc::new(Mutex::new(None));
    let sink: Sink = {
        let (driver, forward, tx) = (driver.clone(), channel_sink(&tx), Mutex::new(tx.clone()));
        Arc::new(move |index, message| {
            let Ok(mut guard) = driver.lock() else { return };
            let Some(lockstep) = guard.as_mut() else {
                drop(guard);
                return forward(index, message);
            };
            let Message::Sms(out) = message else { return };
            if lockstep.ended {
                return;
            }
            let event = match lockstep.on_sms(*out) {
                Ok(true) => Event::Finished,
                Ok(false) => return,
                Err(e) => Event::Failed(e),
            };
            // Finished or failed: the driver's work is over either way (it is dropped with the
            // node, not here in the session's callback).
            lockstep.ended = true;
            if let Ok(tx) = tx.lock() {
                let _ = tx.send(event);
            }
        })
    };
    let _inputs = subscribe_inputs(session, run, instance, &sink, wiring)?;
    let _inbox = Reader::inbox(run, instance, wiring, sink.clone(), tx.clone())?;
    let frames = match wiring.frames {
        FramesMode::Shm => FrameSink::Shm(Box::new(FramePublisher::create(run)?)),
        FramesMode::Zenoh => {
            FrameSink::Zenoh(publisher(session, run, name, &ports::ENVIRONMENT_SUBSTEPS)?)
        }
    };
    let publishers = Publishers {
        run: run.to_owned(),
        frames,
        frame: publisher(session, run, name, &ports::ENVIRONMENT_FRAME)?,
        trial: publisher(session, run, name, &ports::ENVIRONMENT_TRIAL)?,
        report: publisher(session, run, name, &ports::ENVIRONMENT_REPORT)?,
    };
    let presence = Presence::watch(session, run)?;
    let _announced = announce(session, run, instance, wiring)?;
    let protocol = loop {
        match rx.recv().map_err(|_| NodeError::Closed)? {
            Event::Start(p) => break p,
            Event::Stop => return Ok(()),
            Event::Input(..) => tracing::warn!("environment: SMS output before the start, ignored"),
            Event::Failed(e) => return Err(e),
            Event::Finished => {}
        }
    };
    if protocol.run_id.as_str() != publishers.run {
        return Err(NodeError::Protocol(format!(
            "start for run `{}` reached run `{}`",
            protocol.run_id, publishers.run
        )));
    }
    presence.wait_for_all(
        wiring,
        &protocol.wait_for,
        std::time::Duration::from_secs(10),
    )?;
    if let FrameSink::Shm(p) = &publishers.frames {
        p.wait_for_subscribers(1, std::time::Duration::from_secs(10))
            .map_err(|e| NodeError::Protocol(format!("iceoryx2 frames: {e}")))?;
    }
    let modules = AgentModules::build(agent, world, protocol.seed)?;
    let tracked = modules
        .sms
        .fsm_index(&protocol.tracked_fsm)
        .ok_or_else(|| {
            NodeError::Protocol(format!(
                "FSM `{}` (to track) is not in the network",
                protocol.tracked_fsm
            ))
        })?;
    let mut world = World::new(world)?;
    let (finished, missed) = match protocol.free_run {
        Some(factor) => drive_free_run(&mut world, &protocol, factor, tracked, &publishers, &rx)?,
        None => {
            // Held while the first frame goes out: an SMS output that comes back before the
            // driver is in place waits for it instead of missing it.
            let mut slot = driver.lock().map_err(|_| NodeError::Closed)?;
            let lockstep = Lockstep::start(world, protocol.clone(), tracked, publishers)?;
            // No trial at all: the report is out already.
            let over = lockstep.report.is_none();
            *slot = Some(lockstep);
            drop(slot);
            (over || wait_for_the_end(&rx)?, 0)
        }
    };
    let steps = u64::from(protocol.trials) * u64::from(protocol.steps);
    if finished {
        // Stay up (and alive) until the launcher says stop, so that late subscribers still
        // find the report.
        while !matches!(rx.recv(), Ok(Event::Stop) | Err(_)) {}
    }
    crate::node::publish_stats(session, run, name, steps - missed, missed);
    Ok(())
}

/// Free-run: the world advances every `step_s / factor` of wall time whatever the agent does;
/// each step applies the newest command that arrived during it (none: the motors idle, and the
/// step counts as missed). Returns (finished, missed steps).
fn drive_free_run(
    world: &mut World,
    protocol: &Protocol,
    factor: f64,
    tracked: usize,
    publishers: &Publishers<'_>,
    rx: &mpsc::Receiver<Event>,
) -> Result<(bool, u64), NodeError> {
    if !(factor.is_finite() && factor > 0.0) {
        return Err(NodeError::Protocol(format!(
            "free-run real-time factor must be > 0, got {factor}"
        )));
    }
    let step_ns = world.step_duration_ns();
    let period = std::time::Duration::from_secs_f64(world.config().time.step_s / factor);
    let mut report = ReportBuilder::new(tracked, protocol.sample_every, protocol.trials);
    let (mut cycles, mut missed) = (0u64, 0u64);
    let mut next = std::time::Instant::now();
    for trial in 0..protocol.trials {
        world.reset();
        report.start_trial();
        for step in 0..=protocol.steps {
            let stamp = protocol.stamp(trial, step, cycles * step_ns);
            cycles += 1;
            publishers.sense_and_publish(world, &stamp)?;
            next += period;
            let mut command = None;
            loop {
                let now = std::time::Instant::now();
                if now >= next {
                    break;
                }
                match rx.recv_timeout(next - now) {
                    Ok(Event::Stop) => return Ok((false, missed)),
                    Ok(Event::Input(0, Message::Sms(out))) => {
                        report.cycle(
                            &out.stamp,
                            out.broadcast,
                            out.reward.as_ref(),
                            out.command.is_some(),
                        );
                        if out.stamp.trial == trial
                            && let Some(c) = out.command
                        {
                            command = Some(c.command);
                        }
                    }
                    Ok(Event::Failed(e)) => return Err(e),
                    Ok(_) | Err(mpsc::RecvTimeoutError::Timeout) => {}
                    Err(mpsc::RecvTimeoutError::Disconnected) => return Err(NodeError::Closed),
                }
            }
            if stamp.closing {
                publishers.end_trial(world, stamp, &mut report)?;
                break;
            }
            missed += u64::from(command.is_none());
            world.apply_observed(command, |_, _| {})?;
        }
    }
    Publishers::put(&publishers.report, encode(&report.finish()))?;
    Ok((true, missed))
}

/// Waits until the lockstep driver has finished the run (`true`) or the launcher stops it
/// first (`false`).
fn wait_for_the_end(rx: &mpsc::Receiver<Event>) -> Result<bool, NodeError> {
    loop {
        match rx.recv().map_err(|_| NodeError::Closed)? {
            Event::Finished => return Ok(true),
            Event::Stop => return Ok(false),
            Event::Failed(e) => return Err(e),
            Event::Start(_) => tracing::warn!("environment: a second start, ignored"),
            Event::Input(..) => {}
        }
    }
}

/// The lockstep run as a state machine stepped by the SMS's outputs: each output of the cycle
/// in flight is accounted, its command applied (publishing the substep frames), and the next
/// cycle's frame sensed and published.
struct Lockstep {
    world: World,
    protocol: Protocol,
    report: Option<ReportBuilder>,
    publishers: Publishers<'static>,
    /// The cycle whose SMS output is awaited.
    stamp: Stamp,
    cycles: u64,
    step_ns: u64,
    /// Finished or failed: later messages are ignored.
    ended: bool,
}

impl Lockstep {
    /// Starts the first trial and publishes its first frame.
    fn start(
        world: World,
        protocol: Protocol,
        tracked: usize,
        publishers: Publishers<'static>,
    ) -> Result<Self, NodeError> {
        let step_ns = world.step_duration_ns();
        let report = ReportBuilder::new(tracked, protocol.sample_every, protocol.trials);
        let mut lockstep = Self {
            world,
            stamp: protocol.stamp(0, 0, 0),
            protocol,
            report: Some(report),
            publishers,
            cycles: 0,
            step_ns,
            ended: false,
        };
        if lockstep.protocol.trials == 0 {
            lockstep.finish()?;
            return Ok(lockstep);
        }
        lockstep.start_trial(0)?;
        Ok(lockstep)
    }

    fn report(&mut self) -> Result<&mut ReportBuilder, NodeError> {
        self.report
            .as_mut()
            .ok_or_else(|| NodeError::Protocol("SMS output after the run's end".into()))
    }

    fn start_trial(&mut self, trial: u32) -> Result<(), NodeError> {
        self.world.reset();
        self.report()?.start_trial();
        self.next_cycle(trial, 0)
    }

    fn next_cycle(&mut self, trial: u32, step: u32) -> Result<(), NodeError> {
        self.stamp = self.protocol.stamp(trial, step, self.cycles * self.step_ns);
        self.cycles += 1;
        self.publishers
            .sense_and_publish(&mut self.world, &self.stamp)
    }

    fn finish(&mut self) -> Result<(), NodeError> {
        if let Some(report) = self.report.take() {
            Publishers::put(&self.publishers.report, encode(&report.finish()))?;
        }
        Ok(())
    }

    /// The SMS's output for the cycle in flight; `Ok(true)` once the run is over.
    fn on_sms(&mut self, out: SmsCycle) -> Result<bool, NodeError> {
        let stamp = self.stamp.clone();
        if (out.stamp.trial, out.stamp.step) != (stamp.trial, stamp.step) {
            return Err(NodeError::Protocol(format!(
                "SMS output for trial {} step {} while waiting for trial {} step {}",
                out.stamp.trial, out.stamp.step, stamp.trial, stamp.step
            )));
        }
        self.report()?.cycle(
            &stamp,
            out.broadcast,
            out.reward.as_ref(),
            out.command.is_some(),
        );
        if stamp.closing {
            let report = self
                .report
                .as_mut()
                .ok_or_else(|| NodeError::Protocol("trial end after the run's end".into()))?;
            self.publishers
                .end_trial(&self.world, stamp.clone(), report)?;
            if stamp.trial + 1 >= self.protocol.trials {
                self.finish()?;
                return Ok(true);
            }
            self.start_trial(stamp.trial + 1)?;
            return Ok(false);
        }
        let frames = &self.publishers.frames;
        // Sensory Memory wakes while the world steps, and polls for the frames.
        if let FrameSink::Shm(p) = frames {
            p.wake();
        }
        let mut sent = Ok(());
        self.world
            .apply_observed(out.command.as_ref().map(|c| c.command), |substep, w| {
                if sent.is_ok() {
                    sent = frames.raw(&substep_frame(
                        &stamp,
                        substep,
                        w.robot_pose(),
                        &w.box_poses(),
                    ));
                }
            })?;
        sent?;
        self.next_cycle(stamp.trial, stamp.step + 1)?;
        Ok(false)
    }
}
