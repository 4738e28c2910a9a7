//! The node runner: one component of the agent as a Zenoh participant. It subscribes to its
//! input ports (on Zenoh, or in its shared-memory inbox for producers on this host in other
//! processes, as its [`Wiring`] says), declares its liveliness token once it listens, waits
//! for the launcher's start (which carries the protocol and seed), and then processes a cycle
//! whenever every input port holds a message (lockstep: one message per port per cycle, FIFO
//! per publisher), in the thread that delivered the last one.

use crate::adapters::{Adapter, CycleError};
use crate::bad_input::BadInput;
pub(crate) use crate::gate::Dropped;
use crate::gate::{Gate, HELD_BEFORE_START};
pub(crate) use crate::presence::Presence;
pub(crate) use crate::reader::Reader;

use crate::message::Message;
use crate::params::ParamDesk;
use crate::policy::SwitchDesk;
use crate::wiring::Wiring;
use lida_core::InvalidConfig;
use lida_core::config::{AgentConfig, WorldConfig};
use lida_graph::{Instance, MessageType, PortRef, PortType};
use lida_runtime::BuildContext;
use lida_runtime::Protocol;
use lida_transport::ports::ShmPublisher;
use lida_transport::{SessionOptions, TransportError, keys};
use std::collections::VecDeque;
use std::sync::mpsc;
use std::time::Duration;
use zenoh::{Session, Wait};

/// The control port of a run: `lida/<run>/control/start` (payload: the protocol as JSON) and
/// `lida/<run>/control/stop`.
pub fn control_key(run: &str, what: &str) -> String {
    keys::data(run, "control", what)
}

/// Why a node stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// The bus failed.
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// The configs do not fit (normally caught before launch).
    #[error("config: {0}")]
    Config(#[from] InvalidConfig),
    /// A module could not be built (normally caught before launch).
    #[error("config: {0}")]
    Build(#[from] lida_runtime::BuildError),
    /// Inputs of one cycle did not match.
    #[error(transparent)]
    Cycle(#[from] CycleError),
    /// The world failed.
    #[error("world: {0}")]
    World(#[from] lida_environment::WorldError),
    /// The start was meant for another run than the node's.
    #[error("protocol: the start for run `{start}` reached a node of run `{node}`")]
    WrongRun {
        /// The run id in the start's protocol.
        start: String,
        /// The node's run id.
        node: String,
    },
    /// Some participants' liveliness tokens did not show up in time.
    #[error("protocol: components never became visible: {}", missing.join(", "))]
    NotVisible {
        /// Their names.
        missing: Vec<String>,
    },
    /// The FSM whose reward the protocol tracks is not in the agent's network.
    #[error("protocol: FSM `{0}` (to track) is not in the network")]
    UnknownTrackedFsm(String),
    /// The free-run real-time factor is not a positive number.
    #[error("protocol: free-run real-time factor must be > 0, got {0}")]
    BadRealTimeFactor(f64),
    /// No Sensory Memory subscribed to the shared-memory frames in time.
    #[error("protocol: iceoryx2 frames: {0}")]
    FramesNotSubscribed(#[source] lida_transport::frames::FrameError),
    /// The protocol was driven out of step: an SMS output for another cycle than the one in
    /// flight, or after the run's end.
    #[error("protocol: {0}")]
    Driver(#[from] lida_runtime::DriverError),
    /// A component asked of a node is not in the run's graph.
    #[error("no component `{0}` in the graph")]
    NotInGraph(String),
    /// A node was asked to run an external component, which runs as its own command.
    #[error("`{0}` is an external component: it runs as its own command, not in a node")]
    External(String),
    /// Publishing failed.
    #[error("publish on `{key}`: {reason}")]
    Publish {
        /// The key.
        key: String,
        /// Zenoh's words.
        reason: String,
    },
    /// Shared memory (frames or ports) failed.
    #[error("iceoryx2: {0}")]
    SharedMemory(#[from] lida_transport::frames::FrameError),
    /// The session ended under the node.
    #[error("the session closed")]
    Closed,
    /// An error already said on the component's `@failure` key (the launcher prints it).
    #[error("{0} (said to the launcher)")]
    Reported(Box<NodeError>),
    /// A lockstep input's payload did not decode: its cycle can never run.
    #[error(
        "component `{receiver}` cannot read what component `{sender}` sent on its port `{port}`: {reason}"
    )]
    Undecodable {
        /// The component that could not read it.
        receiver: String,
        /// The component that sent it.
        sender: String,
        /// The sender's port.
        port: String,
        /// The decoder's words (with the field).
        reason: String,
    },
}

/// Why a component failed, as it says on its `@failure` key before it goes.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct NodeFailure {
    /// The component.
    pub component: String,
    /// Its error.
    pub error: String,
}

/// What reaches a node's loop.
#[derive(Debug)]
#[allow(clippy::large_enum_variant)] // inputs are the common case; boxing them costs an allocation each
pub(crate) enum Event {
    /// A decoded message on input `index`.
    Input(usize, Message),
    /// The launcher started the run.
    Start(Protocol),
    /// The launcher stopped the run.
    Stop,
    /// The environment's lockstep driver finished the run.
    Finished,
    /// Processing failed (in a subscriber's callback).
    Failed(NodeError),
}

/// Subscribes to the control port; start/stop become events. A start that does not decode or
/// is for another run, and a stop with a payload (the launcher's is empty), are dropped and
/// counted; other control keys are not this subscriber's.
pub(crate) fn subscribe_control(
    session: &Session,
    run: &str,
    tx: mpsc::Sender<Event>,
    dropped: &Dropped,
) -> Result<zenoh::pubsub::Subscriber<()>, TransportError> {
    let key = keys::data(run, "control", "*");
    let (start_key, stop_key) = (control_key(run, "start"), control_key(run, "stop"));
    let (run, dropped) = (run.to_owned(), dropped.clone());
    session
        .declare_subscriber(&key)
        .callback(move |sample| {
            let k = sample.key_expr().as_str();
            let payload = sample.payload().to_bytes();
            let event = if k == start_key {
                match lida_transport::decode::<Protocol>(k, &payload) {
                    Ok(p) if p.run_id.as_str() == run => Event::Start(p),
                    Ok(p) => return dropped.count(format_args!("`{k}`: for run `{}`", p.run_id)),
                    Err(e) => return dropped.count(e),
                }
            } else if k == stop_key && payload.is_empty() {
                Event::Stop
            } else if k == stop_key {
                return dropped.count(format_args!("`{k}`: a stop has no payload"));
            } else {
                // Other control messages (a rewind's mark) are for recorders.
                return;
            };
            let _ = tx.send(event);
        })
        .wait()
        .map_err(|e| TransportError::declare("subscriber", &key, e))
}

/// Where decoded input messages go: (input index, message).
pub(crate) type Sink = std::sync::Arc<dyn Fn(usize, Message) + Send + Sync>;

/// A sink that forwards inputs to a node loop's channel.
pub(crate) fn channel_sink(tx: &mpsc::Sender<Event>) -> Sink {
    let tx = std::sync::Mutex::new(tx.clone());
    std::sync::Arc::new(move |index, message| {
        if let Ok(tx) = tx.lock() {
            let _ = tx.send(Event::Input(index, message));
        }
    })
}

/// The built-in message type of an input of a built-in component (the graph checked that it
/// has one: a built-in's inputs take the table's types).
pub(crate) fn input_type(message: &PortType) -> MessageType {
    match message {
        PortType::Builtin(t) => *t,
        // Unreachable for a resolved graph's built-in instance; decoding then fails loudly.
        PortType::Custom(_) => MessageType::NodeStats,
    }
}

/// The key of the output `port`.
pub(crate) fn key_of(run: &str, port: &PortRef) -> String {
    keys::data(run, &port.component, &port.port)
}

/// Subscribes on Zenoh to the inputs of `instance` that `wiring` does not put on shared
/// memory; a payload that does not decode goes to `bad`.
pub(crate) fn subscribe_inputs(
    session: &Session,
    run: &str,
    instance: &Instance,
    sink: &Sink,
    wiring: &Wiring,
    bad: &std::sync::Arc<BadInput>,
) -> Result<Vec<zenoh::pubsub::Subscriber<()>>, TransportError> {
    let mut subscribers = Vec::new();
    for (index, input) in instance.inputs.iter().enumerate() {
        if wiring.input_over_shm(instance, &input.from) {
            continue;
        }
        let key = key_of(run, &input.from);
        let message = input_type(&input.message);
        let (sink, bad, from) = (sink.clone(), bad.clone(), input.from.clone());
        // Only an external component can send what does not decode; on a built-in's key it is
        // a stranger's, dropped and counted like any stranger's message.
        let external = wiring
            .graph
            .instance(&from.component)
            .is_some_and(|i| matches!(i.role, lida_graph::Role::External(_)));
        let subscriber = session
            .declare_subscriber(&key)
            .callback(move |sample| {
                let k = sample.key_expr().as_str();
                match crate::message::decode(message, k, &sample.payload().to_bytes()) {
                    Ok(message) => sink(index, message),
                    Err(e) if external => bad.on(&from, e),
                    Err(e) => bad.stranger(e),
                }
            })
            .wait()
            .map_err(|e| TransportError::declare("subscriber", &key, e))?;
        subscribers.push(subscriber);
    }
    Ok(subscribers)
}

/// What a component did over a run (`lida/<run>/<component>/stats`, sent at stop).
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct NodeStats {
    /// The component.
    pub component: String,
    /// Cycles processed.
    pub processed: u64,
    /// Steps it skipped (free-run: inputs superseded before it got to them; the environment:
    /// steps with no command in time).
    pub missed: u64,
    /// Messages it dropped: undecodable, for another run, or stamped for a cycle not due.
    #[serde(default)]
    pub dropped: u64,
}

/// Publishes a component's stats.
pub(crate) fn publish_stats(
    session: &Session,
    run: &str,
    component: &str,
    processed: u64,
    missed: u64,
    dropped: u64,
) {
    let stats = NodeStats {
        component: component.to_owned(),
        processed,
        missed,
        dropped,
    };
    if let Err(e) = session
        .put(
            keys::data(run, component, lida_graph::ports::STATS_PORT),
            lida_transport::encode(&stats),
        )
        .wait()
    {
        tracing::warn!("{component}: cannot publish stats: {e}");
    }
}

/// Declares the liveliness token and the `@describe` queryable of `instance`: its pid, its
/// input keys (and which of them arrive over shared memory), its output keys and their types.
pub(crate) fn announce(
    session: &Session,
    run: &str,
    instance: &Instance,
    wiring: &Wiring,
) -> Result<
    (
        zenoh::liveliness::LivelinessToken,
        zenoh::query::Queryable<()>,
    ),
    TransportError,
> {
    let name = instance.name.as_str();
    let describe_key = keys::describe(run, name);
    let description = serde_json::json!({
        "component": name,
        "pid": std::process::id(),
        "inputs": instance.inputs.iter().map(|i| key_of(run, &i.from)).collect::<Vec<_>>(),
        "shm_inputs": instance.inputs.iter()
            .filter(|i| wiring.input_over_shm(instance, &i.from))
            .map(|i| key_of(run, &i.from))
            .collect::<Vec<_>>(),
        "outputs": instance.outputs.iter().map(|o| serde_json::json!({
            "key": keys::data(run, name, &o.port),
            "type": o.message.name(),
        })).collect::<Vec<_>>(),
    })
    .to_string();
    let reply_key = describe_key.clone();
    let queryable = session
        .declare_queryable(&describe_key)
        .callback(move |query| {
            if let Err(e) = query.reply(&reply_key, description.clone()).wait() {
                tracing::warn!("describe reply failed: {e}");
            }
        })
        .wait()
        .map_err(|e| TransportError::declare("queryable", &describe_key, e))?;
    let alive = keys::alive(run, name);
    let token = session
        .liveliness()
        .declare_token(&alive)
        .wait()
        .map_err(|e| TransportError::declare("liveliness token", &alive, e))?;
    Ok((token, queryable))
}

/// The output publishers of a built-in agent component: shared memory for its consumers on
/// this host in other processes, if any, and Zenoh for everyone else.
fn output_publishers(
    session: &Session,
    run: &str,
    instance: &Instance,
    wiring: &Wiring,
) -> Result<
    (
        Option<ShmPublisher>,
        zenoh::pubsub::Publisher<'static>,
        String,
    ),
    NodeError,
> {
    let port = instance.outputs.first().map_or("", |o| o.port.as_str());
    let output = PortRef {
        component: instance.name.clone(),
        port: port.to_owned(),
    };
    let output_key = key_of(run, &output);
    let consumers = wiring.shm_consumers(&output);
    let shm = if consumers.is_empty() {
        None
    } else {
        let names: Vec<&str> = consumers.iter().map(String::as_str).collect();
        Some(ShmPublisher::create(run, &instance.name, port, &names)?)
    };
    // When every consumer reads the port over shared memory, Zenoh carries it for observers
    // only (recorders, `lida topic`): batched, off the critical path.
    let express = wiring.graph.consumers(&output).count() > consumers.len();
    let publisher = session
        .declare_publisher(output_key.clone())
        .express(express)
        // Lockstep cannot lose a message, and a recorder must not: wait, never drop.
        .congestion_control(zenoh::qos::CongestionControl::Block)
        .wait()
        .map_err(|e| TransportError::declare("publisher", &output_key, e))?;
    Ok((shm, publisher, output_key))
}

/// The sink of a component's inputs: queues each message its gate admits and runs every cycle
/// whose inputs are in, in the calling thread; a failure goes to the node's loop.
fn cycle_sink(
    state: &std::sync::Arc<std::sync::Mutex<Lockstep>>,
    tx: &mpsc::Sender<Event>,
) -> Sink {
    let state = state.clone();
    let tx = std::sync::Mutex::new(tx.clone());
    std::sync::Arc::new(move |index, message| {
        let Ok(mut state) = state.lock() else { return };
        let state = &mut *state;
        let key = &state.input_keys[index];
        if !state.gate.started() && state.queues[index].len() >= HELD_BEFORE_START {
            state.gate.drop_held(key);
            return;
        }
        if !state.gate.admit(index, &message.stamp, key) {
            return;
        }
        state.queues[index].push_back(message);
        if let Err(e) = state.run_ready_cycles()
            && let Ok(tx) = tx.lock()
        {
            let _ = tx.send(Event::Failed(e));
        }
    })
}

/// Runs one built-in agent component (not the environment) until the launcher stops the run.
/// `options` opened `session` (the SMS opens a second session like it for remote policies).
#[allow(clippy::too_many_arguments)]
pub fn run_component(
    session: &Session,
    options: &SessionOptions,
    run: &str,
    instance: &Instance,
    agent: &AgentConfig,
    world: &WorldConfig,
    wiring: &Wiring,
) -> Result<(), NodeError> {
    let Some(kind) = instance.kind() else {
        return Err(NodeError::External(instance.name.clone()));
    };
    let (tx, rx) = mpsc::channel();
    let dropped = Dropped::default();
    let _control = subscribe_control(session, run, tx.clone(), &dropped)?;
    let (shm, publisher, output_key) = output_publishers(session, run, instance, wiring)?;
    let row = lida_runtime::registry::kind(kind);
    let desks = desks(session, run, instance, row, wiring)?;
    // Cycles run in the callback that delivers the last input: no hand-off on the critical path.
    let outputs = (shm, publisher, output_key);
    let state = Lockstep::new(run, instance, outputs, desks, &dropped, session);
    let state = std::sync::Arc::new(std::sync::Mutex::new(state));
    let sink = cycle_sink(&state, &tx);
    let bad = BadInput::new(&instance.name, &dropped, &tx);
    let _inputs = subscribe_inputs(session, run, instance, &sink, wiring, &bad)?;
    let shm_frames = instance
        .inputs
        .iter()
        .any(|i| wiring.is_frame(&i.from) && wiring.input_over_shm(instance, &i.from));
    let _frames = if shm_frames {
        Some(Reader::frames(run, sink.clone(), wiring.spin, tx.clone())?)
    } else {
        None
    };
    let _inbox = Reader::inbox(run, instance, wiring, sink.clone(), tx.clone())?;
    let presence = Presence::watch(session, run)?;
    let _progress = serve_progress(session, run, &instance.name, &state)?;
    let _announced = announce(session, run, instance, wiring)?;
    loop {
        let event = match rx.recv_timeout(Duration::from_secs(1)) {
            Ok(e) => e,
            Err(mpsc::RecvTimeoutError::Timeout) => continue,
            Err(mpsc::RecvTimeoutError::Disconnected) => return Err(NodeError::Closed),
        };
        match event {
            Event::Stop => {
                let state = state.lock().map_err(|_| NodeError::Closed)?;
                let (processed, missed) = (state.processed, state.missed);
                publish_stats(
                    session,
                    run,
                    &instance.name,
                    processed,
                    missed,
                    dropped.total(),
                );
                return Ok(());
            }
            Event::Failed(e) => return Err(e),
            Event::Start(_) if state.lock().is_ok_and(|s| s.adapter.is_some()) => {
                dropped.count("a second start of the run");
            }
            Event::Start(protocol) => {
                presence.wait_for_all(wiring, &protocol.wait_for, Duration::from_secs(10))?;
                let policies = crate::policy::registry_for(row, run, options);
                let ctx = BuildContext::new(agent, world, protocol.seed, &policies)?;
                let adapter = started_adapter(instance, wiring, &ctx, &protocol)?;
                bad.start(&protocol);
                let mut state = state.lock().map_err(|_| NodeError::Closed)?;
                state
                    .params
                    .start(agent, world, protocol.seed, policies.clone());
                state.adapter = Some(adapter);
                state.start_gate(&protocol);
                state.run_ready_cycles()?;
            }
            Event::Input(..) | Event::Finished => {}
        }
    }
}

/// The desks of `instance` (of kind `row`): the SMS's live policy switches, if it learns,
/// and its live parameters.
fn desks(
    session: &Session,
    run: &str,
    instance: &Instance,
    row: &lida_runtime::Kind,
    wiring: &Wiring,
) -> Result<(Option<SwitchDesk>, ParamDesk), NodeError> {
    let switches = row
        .learns
        .then(|| SwitchDesk::open(session, run, &instance.name))
        .transpose()?;
    let params = ParamDesk::open(session, run, &instance.name, &wiring.graph)?;
    Ok((switches, params))
}

/// A component's `@progress`: the inputs its lockstep state awaits when asked.
fn serve_progress(
    session: &Session,
    run: &str,
    name: &str,
    state: &std::sync::Arc<std::sync::Mutex<Lockstep>>,
) -> Result<zenoh::query::Queryable<()>, TransportError> {
    let state = state.clone();
    crate::progress::serve(session, run, name, move || {
        state.lock().map_or_else(|_| Vec::new(), |s| s.awaits())
    })
}

/// The adapter of `instance`'s module, built by the registry, for the run `protocol` starts:
/// free-run or lockstep, taking checkpoints or not, its module's state put back from the
/// checkpoint it resumes.
fn started_adapter(
    instance: &Instance,
    wiring: &Wiring,
    ctx: &BuildContext<'_>,
    protocol: &Protocol,
) -> Result<Adapter, NodeError> {
    let graph = &wiring.graph;
    let index = graph.instances.iter().position(|i| i.name == instance.name);
    let index = index.ok_or_else(|| NodeError::NotInGraph(instance.name.clone()))?;
    let module = lida_runtime::registry::build(graph, index, ctx)?;
    let stateful = instance
        .kind()
        .is_some_and(|k| lida_runtime::registry::kind(k).stateful);
    let mut adapter = Adapter::new(instance, module, stateful);
    adapter.asynchronous = protocol.free_run.is_some();
    adapter.checkpoints = protocol.checkpoints;
    if let Some(resume) = &protocol.resume {
        adapter.restore(resume).map_err(CycleError::from)?;
    }
    Ok(adapter)
}

/// A component's lockstep state: its module (once started), a FIFO per input port, its
/// output publishers (shared memory for consumers on this host, if any, and Zenoh).
struct Lockstep {
    adapter: Option<Adapter>,
    queues: Vec<VecDeque<Message>>,
    /// The type of each input (for free-run's explicit "nothing").
    types: Vec<MessageType>,
    shm: Option<ShmPublisher>,
    publisher: zenoh::pubsub::Publisher<'static>,
    output_key: String,
    /// Where its checkpoints go (`<component>/checkpoint`).
    checkpoint_key: String,
    session: Session,
    /// The SMS's live policy switches.
    switches: Option<SwitchDesk>,
    /// Its live parameters.
    params: ParamDesk,
    failed: bool,
    processed: u64,
    missed: u64,
    /// Which messages each input takes.
    gate: Gate,
    /// Each input's key (for the log of drops).
    input_keys: Vec<String>,
    meter: lida_metrics::Meter, // metrics
    dropped: Dropped,           // metrics
}

impl Lockstep {
    /// The state of `instance` of `run` before the start, publishing on `outputs` (shared
    /// memory, Zenoh, its key) and its checkpoints through `session`; its gate counts drops
    /// in `dropped`.
    fn new(
        run: &str,
        instance: &Instance,
        (shm, publisher, output_key): (
            Option<ShmPublisher>,
            zenoh::pubsub::Publisher<'static>,
            String,
        ),
        (switches, params): (Option<SwitchDesk>, ParamDesk),
        dropped: &Dropped,
        session: &Session,
    ) -> Self {
        Self {
            adapter: None,
            queues: vec![VecDeque::new(); instance.inputs.len()],
            types: instance
                .inputs
                .iter()
                .map(|i| input_type(&i.message))
                .collect(),
            shm,
            publisher,
            output_key,
            checkpoint_key: keys::data(run, &instance.name, lida_graph::ports::CHECKPOINT_PORT),
            session: session.clone(),
            switches,
            params,
            failed: false,
            processed: 0,
            missed: 0,
            gate: Gate::new(run, instance.inputs.len(), true, dropped.clone()),
            input_keys: instance
                .inputs
                .iter()
                .map(|i| key_of(run, &i.from))
                .collect(),
            meter: lida_metrics::global().meter(run, &instance.name), // metrics
            dropped: dropped.clone(),                                 // metrics
        }
    }

    /// What the cycle of `stamp` did, for the meter (metrics).
    fn metered<'a>(
        &self,
        stamp: &'a lida_core::Stamp,
        published: usize,
    ) -> lida_metrics::Cycle<'a> {
        lida_metrics::Cycle {
            stamp,
            published: published as u64,
            queue_depth: self.queues.iter().map(VecDeque::len).sum::<usize>() as u64,
            late_total: self.missed,
            dropped_total: self.dropped.total(),
        }
    }

    /// Lockstep: the inputs with nothing queued, each with its source and the stamp due.
    fn awaits(&self) -> Vec<crate::progress::Awaited> {
        let sources = self.input_keys.iter().map(|k| keys::parse(k));
        sources
            .zip(&self.queues)
            .enumerate()
            .filter(|(_, (_, queue))| queue.is_empty())
            .filter_map(|(index, (source, _))| {
                let (_, component, port) = source?;
                let (trial, step) = self.gate.due(index)?;
                Some(crate::progress::Awaited {
                    from: format!("{component}/{port}"),
                    trial,
                    step,
                })
            })
            .collect()
    }

    /// The run started: the gate learns its cycles, and what each input held until now passes
    /// it again, in order.
    fn start_gate(&mut self, protocol: &Protocol) {
        self.gate.start(protocol);
        for (index, queue) in self.queues.iter_mut().enumerate() {
            let key = &self.input_keys[index];
            queue.retain(|m| self.gate.admit(index, &m.stamp, key));
        }
    }

    /// The inputs of the next cycle, if it can run. Lockstep: one message from every port, in
    /// order. Free-run: the newest message of the first port (older ones are missed steps);
    /// the newest of the others, or an explicit "nothing" where none came since the last cycle.
    fn next_inputs(&mut self, asynchronous: bool) -> Option<Vec<Message>> {
        if !asynchronous {
            if self.queues.iter().any(VecDeque::is_empty) {
                return None;
            }
            return Some(
                self.queues
                    .iter_mut()
                    .filter_map(VecDeque::pop_front)
                    .collect(),
            );
        }
        let first = self.queues[0].pop_back()?;
        self.missed += self.queues[0].len() as u64;
        self.queues[0].clear();
        let stamp = first.stamp.clone();
        let mut inputs = vec![first];
        for (index, queue) in self.queues.iter_mut().enumerate().skip(1) {
            let newest = queue.pop_back();
            queue.clear();
            // An input that cannot say "nothing" and has nothing: this step is missed.
            let Some(input) =
                newest.or_else(|| crate::message::nothing_like(self.types[index], &stamp))
            else {
                self.missed += 1;
                return None;
            };
            inputs.push(input);
        }
        Some(inputs)
    }

    /// Runs every cycle whose inputs are in.
    fn run_ready_cycles(&mut self) -> Result<(), NodeError> {
        if self.failed {
            return Ok(());
        }
        let Some(asynchronous) = self.adapter.as_ref().map(|a| a.asynchronous) else {
            return Ok(());
        };
        while let Some(inputs) = self.next_inputs(asynchronous) {
            let Some(adapter) = self.adapter.as_mut() else {
                return Ok(());
            };
            self.processed += 1;
            // The consumers wake while the module works, and poll for its output.
            if let Some(shm) = &self.shm {
                shm.wake();
            }
            if let (Some(desk), Some(sms)) = (&self.switches, adapter.sms()) {
                desk.hand_over(sms);
            }
            if let Some(first) = inputs.first() {
                self.params.before_cycle(&first.stamp, adapter.module_mut());
            }
            let (started, stamp) = (self.meter.start(), inputs.first().map(|m| m.stamp.clone())); // metrics
            let outputs = adapter.cycle(inputs).inspect_err(|_| self.failed = true)?;
            if let (Some(desk), Some(sms)) = (&self.switches, adapter.sms()) {
                desk.report_applied(sms);
            }
            if let Some(checkpoint) = adapter.take_checkpoint() {
                self.session
                    .put(&self.checkpoint_key, lida_transport::encode(&checkpoint))
                    .congestion_control(zenoh::qos::CongestionControl::Block)
                    .wait()
                    .map_err(|e| NodeError::Publish {
                        key: self.checkpoint_key.clone(),
                        reason: e.to_string(),
                    })?;
            }
            let published = outputs.len(); // metrics
            for payload in outputs {
                // The consumers on this host first: they are the critical path.
                if let Some(shm) = &self.shm {
                    shm.publish(&payload).map_err(|e| NodeError::Publish {
                        key: shm.service().to_owned(),
                        reason: e.to_string(),
                    })?;
                }
                self.publisher
                    .put(payload)
                    .wait()
                    .map_err(|e| NodeError::Publish {
                        key: self.output_key.clone(),
                        reason: e.to_string(),
                    })?;
            }
            if let Some(stamp) = &stamp {
                self.meter.end(started, self.metered(stamp, published)); // metrics
                if self.gate.is_last(stamp) {
                    lida_metrics::global().flush(stamp.run_id.as_str()); // metrics
                }
            }
        }
        Ok(())
    }
}
