//! Following a launched run: what the launcher hears becomes the [`Supervisor`]'s events, and
//! its commands are carried out here, on the bus and the children. The rules are all in
//! `supervise.rs`; this file decodes, gates and does.

use super::children::Children;
use super::restart::Keeper;
use super::supervise::{Command, Drain, Event, Participant, Plan, Supervisor};
use super::{LaunchError, LaunchEvent, LaunchObserver, LaunchOptions, RECORDER, VIEWER};
use crate::environment::TrialEnd;
use crate::gate::{Dropped, Gate};
use lida_graph::ports;
use lida_runtime::RunCheckpoint;
use lida_runtime::{Protocol, RunReport};
use lida_transport::{TransportError, decode, encode, keys};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};
use zenoh::{Session, Wait};

/// What a launch follows on: its options, its bus, what it hears, and when it began.
pub(super) struct Bus<'a> {
    pub options: &'a LaunchOptions,
    pub session: &'a Session,
    /// The endpoint the children connect to.
    pub endpoint: &'a str,
    pub rx: &'a mpsc::Receiver<LaunchEvent>,
    pub interrupted: &'a AtomicBool,
    pub started: Instant,
}

/// How a followed run ended well.
pub(super) struct Outcome {
    /// Its report.
    pub report: RunReport,
    /// Liveliness tokens ignored: not the run's participants.
    pub strangers: u64,
    /// The launched recorder died during the run.
    pub recording_lost: bool,
}

/// The keys of the messages the launcher follows, in the run's graph.
struct FollowKeys {
    /// The environment's command input's source: the SMS's outputs.
    sms: String,
    /// The environment's trial ends.
    trial: String,
    /// The environment's report.
    report: String,
    /// The learning-rate switches the SMS applied.
    applied: String,
    /// Every component's failure.
    failure: String,
}

impl FollowKeys {
    fn of(options: &LaunchOptions) -> Self {
        let run = options.protocol.run_id.as_str();
        let sms = super::command_source(&options.graph);
        let environment = options.graph.environment_name();
        Self {
            sms: keys::data(run, &sms.component, &sms.port),
            trial: keys::data(run, environment, ports::ENVIRONMENT_TRIAL.name),
            report: keys::data(run, environment, ports::ENVIRONMENT_REPORT.name),
            applied: keys::data(run, options.graph.learner_name(), ports::APPLIED_PORT),
            failure: keys::failure_all(run),
        }
    }
}

/// A restart under way: where the run goes on from, and why.
struct Rewinding {
    trial: u32,
    dead: String,
}

/// The launcher's view of a run it follows.
struct Follower<'a> {
    bus: &'a Bus<'a>,
    observer: &'a mut dyn LaunchObserver,
    supervisor: Supervisor,
    keys: FollowKeys,
    /// The run's checkpoints.
    keeper: Keeper,
    /// The trial of the newest SMS output seen since the (re)start.
    trial: Option<u32>,
    /// The checkpoint the next start goes on from.
    resume: Option<RunCheckpoint>,
    /// A restart between its kill and its respawn.
    rewinding: Option<Rewinding>,
    /// Which SMS outputs are the run's (the trace and progress show those only).
    gate: Gate,
    /// The trial whose end is due next.
    next_trial: u32,
    /// Messages dropped: undecodable, another run's, out of step.
    dropped: Dropped,
    /// The launched recorder's acknowledgements of rewinds, where it records a run that may
    /// rewind.
    rewound: Option<RewindAcks>,
    /// The live parameter changes heard, for the report.
    param_changes: Vec<lida_runtime::ParamChange>,
}

/// How long the launcher waits for the recorder to acknowledge a rewind: it writes what the
/// dead run left in shared memory first, which on a loaded machine takes a while.
const REWIND_ACK_TIMEOUT: Duration = Duration::from_secs(120);

/// The recorder's acknowledgements of rewinds (`control/rewound`), as the trials rewound to.
struct RewindAcks {
    _subscriber: zenoh::pubsub::Subscriber<()>,
    trials: mpsc::Receiver<u32>,
}

impl RewindAcks {
    fn subscribe(session: &Session, run: &str) -> Result<Self, LaunchError> {
        #[derive(serde::Deserialize)]
        struct Ack {
            trial: u32,
        }
        let (tx, trials) = mpsc::channel();
        let key = crate::node::control_key(run, lida_graph::graph::REWOUND);
        let subscriber = session
            .declare_subscriber(&key)
            .callback(move |sample| {
                if let Ok(ack) =
                    decode::<Ack>(sample.key_expr().as_str(), &sample.payload().to_bytes())
                {
                    let _ = tx.send(ack.trial);
                }
            })
            .wait()
            .map_err(|e| TransportError::declare("subscribe", &key, e))?;
        Ok(Self {
            _subscriber: subscriber,
            trials,
        })
    }

    /// Waits until the recorder has acknowledged the rewind to `trial` (or has exited, or
    /// [`REWIND_ACK_TIMEOUT`] has passed, which is logged: the recording may then keep part
    /// of what was rewound, and the launch's check of the file says so).
    fn wait(&self, trial: u32, children: &mut Children) {
        let deadline = Instant::now() + REWIND_ACK_TIMEOUT;
        while Instant::now() < deadline {
            match self.trials.recv_timeout(Duration::from_millis(50)) {
                Ok(t) if t == trial => return,
                Ok(_) | Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => return,
            }
            if children.recorder_exited().is_some() {
                return;
            }
        }
        tracing::warn!(
            "the recorder did not acknowledge the rewind to trial {trial} within {} s: the \
             recording may keep part of the rewound trial",
            REWIND_ACK_TIMEOUT.as_secs()
        );
    }
}

/// The supervisor's plan of the run `options` describe.
fn plan(options: &LaunchOptions) -> Plan {
    let protocol = &options.protocol;
    let graph = &options.graph;
    Plan {
        components: graph.names().map(str::to_owned).collect(),
        remote: graph
            .names()
            .filter_map(|n| {
                let host = options.placement.host_of(n).filter(|h| *h != "local")?;
                Some((n.to_owned(), host.to_owned()))
            })
            .collect(),
        record: options.record.is_some(),
        view: options.view.is_some(),
        restart: options.restart.restart,
        ready_timeout: options.ready_timeout,
        stall_timeout: options.stall_timeout,
        peer_timeout: options.peer_timeout,
        drain: match protocol.free_run {
            Some(_) => Drain::FreeRun,
            None => Drain::Lockstep {
                expected: u64::from(protocol.trials) * (u64::from(protocol.steps) + 1),
            },
        },
    }
}

/// Follows the run from its start (every participant up) to its end (the report in, and the
/// last SMS outputs drained), or its failure.
pub(super) fn follow(
    bus: &Bus<'_>,
    children: &mut Children,
    observer: &mut dyn LaunchObserver,
) -> Result<Outcome, LaunchError> {
    let mut follower = Follower::new(bus, observer)?;
    follower.restart_gate();
    loop {
        if bus.interrupted.load(Ordering::Relaxed) {
            return Err(LaunchError::Interrupted);
        }
        let mut events = Vec::with_capacity(4);
        if let Some((components, status)) = children.exited() {
            events.push(Event::Exited { components, status });
        }
        if let Some(status) = children.recorder_exited() {
            events.push(Event::RecorderExited(status));
        }
        match bus.rx.recv_timeout(Duration::from_millis(50)) {
            Ok(heard) => events.extend(follower.event(heard)),
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => return Err(LaunchError::Interrupted),
        }
        events.push(Event::Tick);
        for event in events {
            for command in follower.supervisor.on(event, Instant::now()) {
                if let Some(report) = follower.execute(command, children)? {
                    return Ok(Outcome {
                        report,
                        strangers: follower.supervisor.strangers(),
                        recording_lost: follower.supervisor.recording_lost(),
                    });
                }
            }
        }
    }
}

impl<'a> Follower<'a> {
    /// The follower of a run about to start (or go on from `--resume`'s checkpoint).
    fn new(bus: &'a Bus<'a>, observer: &'a mut dyn LaunchObserver) -> Result<Self, LaunchError> {
        let options = bus.options;
        let resume = options.restart.resume.clone();
        let dropped = Dropped::default();
        let gate = Gate::new(options.protocol.run_id.as_str(), 1, false, dropped.clone());
        let outputs = resume
            .as_ref()
            .map_or(0, |c| cycles_before(&options.protocol, c));
        let rewound = match options.record.is_some() && options.restart.restart {
            true => Some(RewindAcks::subscribe(
                bus.session,
                options.protocol.run_id.as_str(),
            )?),
            false => None,
        };
        Ok(Follower {
            rewound,
            bus,
            observer,
            supervisor: Supervisor::new(plan(options), outputs, Instant::now()),
            keys: FollowKeys::of(options),
            keeper: Keeper::new(&options.graph, &options.protocol, &options.restart)?,
            trial: None,
            resume,
            rewinding: None,
            gate,
            next_trial: 0,
            dropped,
            param_changes: Vec::new(),
        })
    }

    /// What the supervisor hears of `heard` (decoded, and gated where it is the run's).
    fn event(&mut self, heard: LaunchEvent) -> Option<Event> {
        let options = self.bus.options;
        let participant = |name: &str| {
            Participant::of(
                name,
                &options.graph,
                options.record.is_some(),
                options.view.is_some(),
            )
        };
        match heard {
            LaunchEvent::Alive(name) => {
                Some(participant(&name).map_or(Event::Stranger, Event::Alive))
            }
            LaunchEvent::Dead(name) => participant(&name).map(Event::Dead),
            // Outputs before the start are a killed generation's: the run rewound past them.
            LaunchEvent::Sms(bytes) if self.supervisor.running() => {
                self.on_sms(&bytes).then_some(Event::Output)
            }
            LaunchEvent::Sms(_) | LaunchEvent::Stats(_) => None,
            LaunchEvent::Trial(bytes) => self.on_trial(&bytes).then_some(Event::TrialEnd),
            LaunchEvent::Report(bytes) => self.on_report(&bytes).map(Event::Report),
            LaunchEvent::Applied(bytes) => {
                self.keeper.on_applied(&self.keys.applied, &bytes);
                None
            }
            LaunchEvent::Param(bytes) => {
                self.on_param(&bytes);
                None
            }
            LaunchEvent::Checkpoint(component, bytes) => {
                if self.supervisor.running() {
                    self.keeper.on_checkpoint(&component, &bytes);
                }
                None
            }
            LaunchEvent::Failure(bytes) => self.failure(&bytes),
        }
    }

    /// Carries out `command`; the report once the run is over.
    fn execute(
        &mut self,
        command: Command,
        children: &mut Children,
    ) -> Result<Option<RunReport>, LaunchError> {
        match command {
            Command::Start { recorder } => self.start(recorder)?,
            Command::KillNodes { dead } => self.kill_nodes(dead, children)?,
            Command::Respawn => self.respawn(children)?,
            Command::RemoveDeadShmNodes => remove_dead_shm_nodes(),
            Command::Warn(text) => tracing::warn!("{text}"),
            Command::Dropped(why) => self.dropped.count(why),
            Command::Stalled => return Err(self.stall_error()),
            Command::Finish(mut report) => {
                report.dropped_messages = self.dropped.total();
                return Ok(Some(report));
            }
            Command::Fail(error) => return Err(error),
        }
        Ok(None)
    }

    /// A component's `@failure`, if it is one of the graph's.
    fn failure(&self, bytes: &[u8]) -> Option<Event> {
        let key = &self.keys.failure;
        match decode::<crate::node::NodeFailure>(key, bytes) {
            Ok(f) if self.bus.options.graph.instance(&f.component).is_some() => {
                Some(Event::Failed {
                    component: f.component,
                    error: f.error,
                })
            }
            Ok(f) => {
                let who = f.component;
                self.dropped.count(format_args!(
                    "`{key}`: a failure of `{who}`, not in the graph"
                ));
                None
            }
            Err(e) => {
                self.dropped.count(e);
                None
            }
        }
    }

    /// The stall, with what every component awaits.
    fn stall_error(&self) -> LaunchError {
        let options = self.bus.options;
        let run = options.protocol.run_id.as_str();
        let answers = crate::progress::ask(self.bus.session, run, Duration::from_secs(2));
        let names: Vec<&str> = options.graph.names().collect();
        LaunchError::Stalled {
            seconds: options.stall_timeout.as_secs_f64(),
            missing: crate::progress::describe(&answers, &names),
        }
    }

    /// A trial's end: shown, and `true`, if it is the one due (the closing cycle of the next
    /// trial).
    fn on_trial(&mut self, bytes: &[u8]) -> bool {
        let key = &self.keys.trial;
        let protocol = &self.bus.options.protocol;
        match decode::<TrialEnd>(key, bytes) {
            Ok(end)
                if end.stamp.run_id == protocol.run_id
                    && (end.stamp.trial, end.stamp.step) == (self.next_trial, protocol.steps)
                    && end.stamp.closing =>
            {
                self.next_trial += 1;
                self.observer.on_trial(&end);
                return true;
            }
            Ok(end) => self.dropped.count(format_args!(
                "`{key}`: trial {} step {} is not the end due (trial {})",
                end.stamp.trial, end.stamp.step, self.next_trial
            )),
            Err(e) => self.dropped.count(e),
        }
        false
    }

    /// The run's report, if it is one of this run's length.
    fn on_report(&mut self, bytes: &[u8]) -> Option<RunReport> {
        let trials = self.bus.options.protocol.trials as usize;
        match decode::<RunReport>(&self.keys.report, bytes) {
            Ok(mut report) if report.trials.len() == trials => {
                report.param_changes = std::mem::take(&mut self.param_changes);
                return Some(report);
            }
            Ok(report) => {
                let key = &self.keys.report;
                let got = report.trials.len();
                self.dropped.count(format_args!(
                    "`{key}`: {got} trials, not the run's {trials}"
                ));
            }
            Err(e) => self.dropped.count(e),
        }
        None
    }

    /// A live parameter change: told to the observer, kept for the report, in the order
    /// heard (garbage is counted as dropped).
    fn on_param(&mut self, bytes: &[u8]) {
        match decode::<lida_runtime::ParamChange>("param/applied", bytes) {
            Ok(change) => {
                self.observer.on_param_change(&change);
                self.param_changes.push(change);
            }
            Err(e) => self.dropped.count(e),
        }
    }

    /// The launcher's gate and the trial end due, from the start or the checkpoint the run
    /// goes on from (after a restart or with `--resume`).
    fn restart_gate(&mut self) {
        let mut protocol = self.bus.options.protocol.clone();
        protocol.resume = self.resume.clone().map(Box::new);
        self.gate.start(&protocol);
        self.next_trial = self.resume.as_ref().map_or(0, RunCheckpoint::trial);
    }

    /// An SMS output: shown, and `true`, if it is the run's cycle due.
    fn on_sms(&mut self, bytes: &[u8]) -> bool {
        match decode::<lida_core::Stamped<lida_core::SmsCycle>>(&self.keys.sms, bytes) {
            Ok(cycle) if self.gate.admit(0, &cycle.stamp, &self.keys.sms) => {
                let trial = cycle.stamp.trial;
                if self.trial.is_none_or(|t| t < trial) {
                    self.trial = Some(trial);
                    if self.bus.options.restart.checkpoints() {
                        let len = self.observer.trace_len();
                        self.keeper.on_trial_output(trial, len);
                    }
                }
                self.observer.on_sms(&cycle);
                true
            }
            Ok(_) => false,
            Err(e) => {
                self.dropped.count(e);
                false
            }
        }
    }

    /// Every participant is up: starts the run (telling the nodes to wait for the recorder if
    /// its token is up).
    fn start(&mut self, recorder_alive: bool) -> Result<(), LaunchError> {
        let options = self.bus.options;
        self.observer
            .on_ready(self.bus.endpoint, self.bus.started.elapsed());
        let mut protocol = options.protocol.clone();
        if recorder_alive {
            protocol.wait_for.push(RECORDER.into());
        }
        if options.view.is_some() {
            protocol.wait_for.push(VIEWER.into());
        }
        protocol.checkpoints = options.restart.checkpoints();
        protocol.resume = self.resume.clone().map(Box::new);
        let run = protocol.run_id.as_str();
        self.bus
            .session
            .put(crate::node::control_key(run, "start"), encode(&protocol))
            .wait()
            .map_err(|e| TransportError::declare("put", "control/start", e))?;
        Ok(())
    }

    /// `dead` died: the run goes back to the newest complete checkpoint and every node
    /// stops (those on other hosts are told to).
    fn kill_nodes(&mut self, dead: String, children: &mut Children) -> Result<(), LaunchError> {
        let options = self.bus.options;
        let checkpoint = self.keeper.rewind(&dead)?;
        let trial = checkpoint.as_ref().map_or(0, RunCheckpoint::trial);
        tracing::warn!("`{dead}` died: every node restarts, the run goes on from trial {trial}");
        children.kill_nodes();
        let remote = remote_hosts(options);
        if !remote.is_empty() {
            // Nodes on other hosts are not the launcher's to kill: still running, they stop
            // when told; gone (their host apart longer than the peer timeout), they are gone.
            let run = options.protocol.run_id.as_str();
            let stop = crate::node::control_key(run, "stop");
            let _ = self.bus.session.put(stop, Vec::<u8>::new()).wait();
            eprintln!(
                "waiting up to {:.0} s for the components on {} to start again (the commands \
                 printed at the start)",
                options.ready_timeout.as_secs_f64(),
                remote.join(", ")
            );
        }
        self.resume = checkpoint;
        self.rewinding = Some(Rewinding { trial, dead });
        Ok(())
    }

    /// The killed nodes are gone: the rewind is marked, the recorder's acknowledgement awaited
    /// (it drains what the dead nodes left in shared memory first), their shared memory
    /// cleaned up, the trace cut back, and the nodes started again (once they are all up,
    /// they go on from the checkpoint).
    fn respawn(&mut self, children: &mut Children) -> Result<(), LaunchError> {
        let Some(Rewinding { trial, dead }) = self.rewinding.take() else {
            return Ok(());
        };
        let run = self.bus.options.protocol.run_id.as_str();
        let mark = Rewind {
            trial,
            component: &dead,
        };
        let _ = self
            .bus
            .session
            .put(
                crate::node::control_key(run, lida_graph::graph::REWIND),
                encode(&mark),
            )
            .wait();
        // The recorder writes what the dead nodes left in shared memory before their dead
        // iceoryx2 nodes are removed, which would discard it.
        if let Some(acks) = &self.rewound {
            acks.wait(trial, children);
        }
        remove_dead_shm_nodes();
        let checkpoint = self.resume.as_ref();
        self.observer
            .rewind(trial, checkpoint.and_then(|c| c.trace_len));
        let outputs = checkpoint.map_or(0, |c| cycles_before(&self.bus.options.protocol, c));
        self.trial = None;
        self.restart_gate();
        children.respawn_nodes()?;
        self.supervisor.respawned(outputs, Instant::now());
        Ok(())
    }
}

/// The other hosts of the placement whose nodes are started by hand (not over ssh).
fn remote_hosts(options: &LaunchOptions) -> Vec<String> {
    let placement = &options.placement;
    let mut hosts: Vec<String> = placement
        .processes
        .iter()
        .map(|p| p.host.clone())
        .filter(|h| h != "local" && placement.ssh_host(h).is_none())
        .collect();
    hosts.sort();
    hosts.dedup();
    hosts
}

/// A participant that read shared memory died: removing its dead iceoryx2 node disconnects
/// its full buffers, which would block the run's publishers.
fn remove_dead_shm_nodes() {
    if let Err(e) = lida_transport::frames::cleanup_stale() {
        tracing::warn!("iceoryx2 cleanup: {e}");
    }
}

/// The mark of a rewind (`control/rewind`): the trial the run goes on from, and whose death
/// caused it.
#[derive(serde::Serialize)]
struct Rewind<'a> {
    trial: u32,
    component: &'a str,
}

/// The SMS outputs of the trials before `checkpoint`'s (each trial has steps + 1 cycles).
fn cycles_before(protocol: &Protocol, checkpoint: &RunCheckpoint) -> u64 {
    u64::from(checkpoint.trial()) * (u64::from(protocol.steps) + 1)
}
