//! The environment node: owns the world and time. For each cycle it senses, publishes the
//! frame, and (lockstep) waits for the SMS's output stamped with that cycle before it applies
//! the command and advances, or (free-run) applies the newest command when the step's wall time
//! is up. Both follow the same `ProtocolDriver` as the in-process executor, which also
//! accounts the run; the node publishes each trial's metrics and, at the end, the run report.
//!
//! - `lockstep.rs`: stepped in the callback that delivers the SMS's output.
//! - `free_run.rs`: a loop on the wall clock.

use crate::frames::{FramesMode, cycle_frame};
use crate::gate::{Gate, gated_sink};
use crate::message::{Body, Message};
use crate::node::{
    Dropped, Event, NodeError, Presence, Reader, Sink, announce, channel_sink, key_of,
    subscribe_control, subscribe_inputs,
};
use crate::wiring::Wiring;
use lida_config::AgentModules;
use lida_core::Stamp;
use lida_core::config::{AgentConfig, WorldConfig};
use lida_environment::{TrialMetrics, World};
use lida_graph::{Instance, ports};
use lida_runtime::ProtocolDriver;
use lida_transport::frames::FramePublisher;
use lida_transport::{TransportError, encode, keys};
use serde::{Deserialize, Serialize};
use std::sync::{Arc, Mutex, mpsc};
use zenoh::{Session, Wait};

mod free_run;
mod lockstep;

use free_run::drive_free_run;
use lockstep::EnvironmentLockstep;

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
    /// `environment/checkpoint`: the accounting at each trial's start, when asked for.
    checkpoint: Option<zenoh::pubsub::Publisher<'a>>,
}

impl Publishers<'static> {
    /// The environment `name`'s publishers: its frames on the path `wiring` says, and its
    /// frame, trial and report ports on Zenoh.
    fn declare(
        session: &Session,
        run: &str,
        name: &str,
        wiring: &Wiring,
    ) -> Result<Self, NodeError> {
        let frames = match wiring.frames {
            FramesMode::Shm => FrameSink::Shm(Box::new(FramePublisher::create(run)?)),
            FramesMode::Zenoh => {
                FrameSink::Zenoh(publisher(session, run, name, &ports::ENVIRONMENT_SUBSTEPS)?)
            }
        };
        Ok(Self {
            run: run.to_owned(),
            frames,
            frame: publisher(session, run, name, &ports::ENVIRONMENT_FRAME)?,
            trial: publisher(session, run, name, &ports::ENVIRONMENT_TRIAL)?,
            report: publisher(session, run, name, &ports::ENVIRONMENT_REPORT)?,
            checkpoint: None,
        })
    }
}

impl Publishers<'_> {
    /// Senses the world and publishes the cycle frame: over shared memory when that is the
    /// frame path, and always on Zenoh (`environment/frame`) for every other listener.
    fn sense_and_publish(&self, world: &mut World, stamp: Stamp) -> Result<(), NodeError> {
        let frame = world.sense(stamp);
        if matches!(self.frames, FrameSink::Shm(_)) {
            self.frames.raw(&cycle_frame(&frame))?;
        }
        Self::put(&self.frame, encode(&frame))
    }

    /// Publishes the end of the trial whose closing cycle is `stamp`; returns its metrics.
    fn end_trial(&self, world: &World, stamp: Stamp) -> Result<TrialMetrics, NodeError> {
        let end = TrialEnd {
            stamp,
            metrics: world.metrics(),
        };
        Self::put(&self.trial, encode(&end))?;
        Ok(end.metrics)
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
    let dropped = Dropped::default();
    let _control = subscribe_control(session, run, tx.clone(), &dropped)?;
    // Lockstep steps the world in the callback that delivers the SMS's output: no thread
    // hand-off on the critical path. Until the lockstep exists (and in free-run) outputs go to
    // this thread's channel. Only the outputs of the cycle due pass (none before the start).
    let slot: Arc<Mutex<Option<EnvironmentLockstep>>> = Arc::new(Mutex::new(None));
    let gate = Arc::new(Mutex::new(Gate::new(
        run,
        instance.inputs.len(),
        false,
        dropped.clone(),
    )));
    let input_keys = instance.inputs.iter().map(|i| key_of(run, &i.from));
    let sink = gated_sink(&gate, input_keys.collect(), lockstep_sink(&slot, &tx));
    let bad = crate::bad_input::BadInput::new(name, &dropped, &tx);
    let _inputs = subscribe_inputs(session, run, instance, &sink, wiring, &bad)?;
    let _inbox = Reader::inbox(run, instance, wiring, sink.clone(), tx.clone())?;
    let publishers = Publishers::declare(session, run, name, wiring)?;
    let presence = Presence::watch(session, run)?;
    let _progress = serve_progress(session, run, instance, &gate)?;
    let _announced = announce(session, run, instance, wiring)?;
    let Some(protocol) = wait_for_start(&rx, &publishers.run)? else {
        return Ok(());
    };
    gate.lock().map_err(|_| NodeError::Closed)?.start(&protocol);
    bad.start(&protocol);
    presence.wait_for_all(
        wiring,
        &protocol.wait_for,
        std::time::Duration::from_secs(10),
    )?;
    if let FrameSink::Shm(p) = &publishers.frames {
        p.wait_for_subscribers(1, std::time::Duration::from_secs(10))
            .map_err(NodeError::FramesNotSubscribed)?;
    }
    let (mut world, driver) = world_and_driver(agent, world, &protocol)?;
    let mut publishers = publishers;
    if protocol.checkpoints {
        publishers.checkpoint = Some(checkpoint_publisher(session, run, name)?);
    }
    let (finished, missed) = match protocol.free_run {
        Some(factor) => drive_free_run(&mut world, driver, factor, &publishers, &rx)?,
        None => {
            // Held while the first frame goes out: an SMS output that comes back before the
            // lockstep is in place waits for it instead of missing it.
            let mut slot = slot.lock().map_err(|_| NodeError::Closed)?;
            // No trial at all: over already, the report is out.
            let (mut lockstep, over) = EnvironmentLockstep::start(world, driver, publishers)?;
            lockstep.meter = lida_metrics::global().meter(run, name); // metrics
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
    let processed = steps - missed;
    crate::node::publish_stats(session, run, name, processed, missed, dropped.total());
    Ok(())
}

/// The environment's `@progress`: in lockstep, every input's stamp due (it steps on each).
fn serve_progress(
    session: &Session,
    run: &str,
    instance: &Instance,
    gate: &Arc<Mutex<Gate>>,
) -> Result<zenoh::query::Queryable<()>, TransportError> {
    let sources: Vec<String> = instance
        .inputs
        .iter()
        .map(|i| format!("{}/{}", i.from.component, i.from.port))
        .collect();
    let gate = gate.clone();
    crate::progress::serve(session, run, &instance.name, move || {
        let Ok(gate) = gate.lock() else {
            return Vec::new();
        };
        let due = sources.iter().enumerate();
        due.filter_map(|(index, from)| {
            let (trial, step) = gate.due(index)?;
            Some(crate::progress::Awaited {
                from: from.clone(),
                trial,
                step,
            })
        })
        .collect()
    })
}

/// The world of the run and its protocol's driver: new, or going on from the checkpoint in
/// `protocol` (a restarted or resumed launch).
fn world_and_driver(
    agent: &AgentConfig,
    world: &WorldConfig,
    protocol: &lida_runtime::Protocol,
) -> Result<(World, ProtocolDriver), NodeError> {
    let modules = AgentModules::build(agent, world, protocol.seed)?;
    let tracked = modules
        .sms
        .fsm_index(&protocol.tracked_fsm)
        .ok_or_else(|| NodeError::UnknownTrackedFsm(protocol.tracked_fsm.clone()))?;
    let world = World::seeded(world, protocol.seed)?;
    let step_ns = world.step_duration_ns();
    let driver = match &protocol.resume {
        Some(resume) => ProtocolDriver::resume(protocol.clone(), step_ns, resume.driver.clone()),
        None => ProtocolDriver::new(protocol.clone(), step_ns, tracked),
    };
    Ok((world, driver))
}

/// The publisher of the environment's checkpoints (`<environment>/checkpoint`).
fn checkpoint_publisher(
    session: &Session,
    run: &str,
    name: &str,
) -> Result<zenoh::pubsub::Publisher<'static>, NodeError> {
    let key = keys::data(run, name, ports::CHECKPOINT_PORT);
    Ok(session
        .declare_publisher(key.clone())
        .congestion_control(zenoh::qos::CongestionControl::Block)
        .wait()
        .map_err(|e| TransportError::declare("publisher", &key, e))?)
}

/// The sink of the environment's input (the SMS's outputs): once the lockstep is in `slot`,
/// each output steps it in the delivering callback (no thread hand-off on the critical path);
/// before that, and in free-run, outputs go to the node's channel.
fn lockstep_sink(slot: &Arc<Mutex<Option<EnvironmentLockstep>>>, tx: &mpsc::Sender<Event>) -> Sink {
    let (slot, forward, tx) = (slot.clone(), channel_sink(tx), Mutex::new(tx.clone()));
    Arc::new(move |index, message| {
        let Ok(mut guard) = slot.lock() else { return };
        let Some(lockstep) = guard.as_mut() else {
            drop(guard);
            return forward(index, message);
        };
        let Message {
            stamp,
            body: Body::Sms(out),
        } = message
        else {
            return;
        };
        if lockstep.ended {
            return;
        }
        let event = match lockstep.on_sms(&stamp, &out) {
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
}

/// Waits for the launcher's start of run `run` (`None`: stopped before it started).
fn wait_for_start(
    rx: &mpsc::Receiver<Event>,
    run: &str,
) -> Result<Option<lida_runtime::Protocol>, NodeError> {
    let protocol = loop {
        match rx.recv().map_err(|_| NodeError::Closed)? {
            Event::Start(p) => break p,
            Event::Stop => return Ok(None),
            Event::Input(..) => tracing::warn!("environment: SMS output before the start, ignored"),
            Event::Failed(e) => return Err(e),
            Event::Finished => {}
        }
    };
    if protocol.run_id.as_str() != run {
        return Err(NodeError::WrongRun {
            start: protocol.run_id.as_str().to_owned(),
            node: run.to_owned(),
        });
    }
    Ok(Some(protocol))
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
