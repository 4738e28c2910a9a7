//! Following a launched run: from the start (every participant up) to its end (the report in,
//! and the last SMS outputs drained), as a closed set of phases.

use super::children::Children;
use super::restart::Keeper;
use super::{LAUNCHER, LaunchError, LaunchEvent, LaunchObserver, LaunchOptions};
use crate::environment::TrialEnd;
use crate::gate::{Dropped, Gate};
use lida_graph::ports;
use lida_runtime::RunCheckpoint;
use lida_runtime::{Protocol, RunReport};
use lida_transport::{TransportError, decode, encode, keys};
use std::collections::BTreeSet;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};
use zenoh::{Session, Wait};

/// Where a launched run is, as the launcher follows it.
enum Phase<'a> {
    /// Waiting for these participants' liveliness tokens before the start.
    Starting {
        /// Not up yet.
        waiting: Vec<&'a str>,
        /// Whether the recorder's token is up: the nodes are told to wait for it only then.
        recorder_alive: bool,
    },
    /// Started; the report has not come.
    Running,
    /// The report is in; the last SMS outputs may still be on their way ([`Drain`]).
    Draining {
        /// The report.
        report: RunReport,
        /// When the report came (free-run: or the last output after it).
        since: Instant,
    },
}

/// When a run whose report is in is over. The report comes from the environment, the SMS's
/// outputs from the SMS: no order holds between two publishers, so the last outputs may arrive
/// after the report. In lockstep the launcher knows how many there are; in free-run it waits
/// for a quiet moment.
enum Drain {
    /// Until every one of `expected` outputs is seen, or 5 s after the report.
    Lockstep { expected: u64 },
    /// Until 200 ms pass without an output.
    FreeRun,
}

impl Drain {
    fn new(protocol: &Protocol) -> Self {
        match protocol.free_run {
            Some(_) => Drain::FreeRun,
            None => Drain::Lockstep {
                expected: u64::from(protocol.trials) * (u64::from(protocol.steps) + 1),
            },
        }
    }

    /// Whether draining is over, `outputs` seen so far and `since` the report (or, in
    /// free-run, the last output).
    fn over(&self, outputs: u64, since: Instant) -> bool {
        match *self {
            Drain::Lockstep { expected } if outputs >= expected => true,
            Drain::Lockstep { expected } if since.elapsed() > Duration::from_secs(5) => {
                tracing::warn!(
                    "saw {outputs} of the run's {expected} SMS outputs: the trace and progress miss the rest"
                );
                true
            }
            Drain::Lockstep { .. } => false,
            Drain::FreeRun => since.elapsed() > Duration::from_millis(200),
        }
    }
}

/// The launcher's view of a run it follows, for [`Follower::on_event`].
struct Follower<'a> {
    options: &'a LaunchOptions,
    session: &'a Session,
    endpoint: &'a str,
    observer: &'a mut dyn LaunchObserver,
    started: Instant,
    drain: Drain,
    /// SMS outputs seen (counting those of the trials before a checkpoint resumed from).
    outputs: u64,
    /// The keys its events arrive on (for error messages).
    keys: FollowKeys,
    /// When the participants must be up by (the start, or a restart).
    deadline: Instant,
    /// The run's checkpoints.
    keeper: Keeper,
    /// The trial of the newest SMS output seen since the (re)start.
    trial: Option<u32>,
    /// The checkpoint the next start goes on from.
    resume: Option<RunCheckpoint>,
    /// The participants whose liveliness tokens are up.
    alive: BTreeSet<String>,
    /// Which SMS outputs are the run's (the trace and progress show those only).
    gate: Gate,
    /// The trial whose end is due next.
    next_trial: u32,
    /// Messages dropped: undecodable, another run's, out of step.
    dropped: Dropped,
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
        }
    }
}

impl<'a> Follower<'a> {
    /// The follower of a run about to start (or go on from `--resume`'s checkpoint).
    fn new(
        options: &'a LaunchOptions,
        session: &'a Session,
        endpoint: &'a str,
        observer: &'a mut dyn LaunchObserver,
        started: Instant,
    ) -> Result<Self, LaunchError> {
        let resume = options.restart.resume.clone();
        let dropped = Dropped::default();
        let gate = Gate::new(options.protocol.run_id.as_str(), 1, false, dropped.clone());
        let follower = Follower {
            options,
            session,
            endpoint,
            observer,
            started,
            drain: Drain::new(&options.protocol),
            outputs: resume
                .as_ref()
                .map_or(0, |c| cycles_before(&options.protocol, c)),
            keys: FollowKeys::of(options),
            deadline: Instant::now() + options.ready_timeout,
            keeper: Keeper::new(&options.graph, &options.protocol, &options.restart)?,
            trial: None,
            resume,
            alive: BTreeSet::new(),
            gate,
            next_trial: 0,
            dropped,
        };
        Ok(follower)
    }
}

#[allow(clippy::too_many_arguments)]
pub(super) fn follow(
    options: &LaunchOptions,
    session: &Session,
    endpoint: &str,
    rx: &mpsc::Receiver<LaunchEvent>,
    children: &mut Children,
    observer: &mut dyn LaunchObserver,
    interrupted: &AtomicBool,
    started: Instant,
) -> Result<RunReport, LaunchError> {
    let mut waiting: Vec<&str> = options.graph.names().collect();
    if options.record.is_some() {
        waiting.push("recorder");
    }
    if options.view.is_some() {
        waiting.push("viewer");
    }
    let mut follower = Follower::new(options, session, endpoint, observer, started)?;
    follower.restart_gate();
    let mut phase = Phase::Starting {
        waiting,
        recorder_alive: false,
    };
    loop {
        phase = match phase {
            Phase::Draining { mut report, since }
                if follower.drain.over(follower.outputs, since) =>
            {
                report.dropped_messages = follower.dropped.total();
                return Ok(report);
            }
            phase => phase,
        };
        if interrupted.load(Ordering::Relaxed) {
            return Err(LaunchError::Interrupted);
        }
        if let Some((components, status)) = children.exited() {
            if !options.restart.restart {
                return Err(LaunchError::ComponentDied {
                    component: components,
                    status,
                });
            }
            let first = components.split(',').next().unwrap_or_default().to_owned();
            tracing::warn!("`{components}` exited ({status})");
            phase = follower.restart(&first, children, rx)?;
            continue;
        }
        if let Phase::Starting { waiting, .. } = &phase {
            // Before the start, a recorder that exited (it could not create its file, say: it
            // said why) fails the launch at once; during the run its token's loss is enough.
            if let Some(status) = children.recorder_exited() {
                return Err(LaunchError::RecorderFailed { status });
            }
            if Instant::now() > follower.deadline {
                return Err(LaunchError::NotReady {
                    seconds: options.ready_timeout.as_secs(),
                    missing: waiting.join(", "),
                });
            }
        }
        phase = match rx.recv_timeout(Duration::from_millis(50)) {
            Ok(event) => follower.on_event(phase, event, children, rx)?,
            Err(mpsc::RecvTimeoutError::Timeout) => phase,
            Err(mpsc::RecvTimeoutError::Disconnected) => return Err(LaunchError::Interrupted),
        };
    }
}

impl<'a> Follower<'a> {
    /// The phase after `event`. A payload that does not decode is reported and dropped, never
    /// fatal.
    fn on_event(
        &mut self,
        phase: Phase<'a>,
        event: LaunchEvent,
        children: &mut Children,
        rx: &mpsc::Receiver<LaunchEvent>,
    ) -> Result<Phase<'a>, LaunchError> {
        Ok(match (phase, event) {
            (phase, LaunchEvent::Alive(name)) if !self.alive.insert(name.clone()) => phase,
            (
                Phase::Starting {
                    mut waiting,
                    mut recorder_alive,
                },
                LaunchEvent::Alive(name),
            ) => {
                recorder_alive |= name == "recorder";
                waiting.retain(|w| *w != name);
                if waiting.is_empty() {
                    self.start(recorder_alive)?;
                    Phase::Running
                } else {
                    Phase::Starting {
                        waiting,
                        recorder_alive,
                    }
                }
            }
            (phase, LaunchEvent::Alive(_)) => phase,
            (phase, LaunchEvent::Dead(name)) if !self.alive.remove(&name) => phase,
            (_, LaunchEvent::Dead(name))
                if self.is_remote(&name) && !self.options.restart.restart =>
            {
                return Err(self.unreachable(name, rx));
            }
            (_, LaunchEvent::Dead(name))
                if name != LAUNCHER && name != "recorder" && self.options.restart.restart =>
            {
                self.restart(&name, children, rx)?
            }
            (_, LaunchEvent::Dead(name)) if name != LAUNCHER && name != "recorder" => {
                let status = children
                    .exited()
                    .map(|(_, s)| s)
                    .unwrap_or_else(|| "liveliness lost".into());
                return Err(LaunchError::ComponentDied {
                    component: name,
                    status,
                });
            }
            (phase, LaunchEvent::Dead(name)) if name == "recorder" => recorder_gone(phase),
            (phase, LaunchEvent::Dead(_)) => phase,
            // Outputs before the start are a killed generation's: the run rewound past them.
            (phase @ Phase::Starting { .. }, LaunchEvent::Sms(_)) => phase,
            (phase, LaunchEvent::Sms(bytes)) => self.on_sms(phase, &bytes),
            (phase, LaunchEvent::Applied(bytes)) => {
                self.keeper.on_applied(&self.keys.applied, &bytes);
                phase
            }
            (phase, LaunchEvent::Checkpoint(component, bytes)) => {
                if !matches!(phase, Phase::Starting { .. }) {
                    self.keeper.on_checkpoint(&component, &bytes);
                }
                phase
            }
            (phase, LaunchEvent::Trial(bytes)) => {
                self.on_trial(&bytes);
                phase
            }
            (Phase::Running, LaunchEvent::Report(bytes)) => self.on_report(&bytes),
            (phase, LaunchEvent::Report(_)) => {
                self.dropped
                    .count("a report before the start or after the run's");
                phase
            }
            (phase, LaunchEvent::Stats(_)) => phase,
        })
    }

    /// The other hosts of the placement whose nodes are started by hand (not over ssh).
    fn remote_hosts(&self) -> Vec<String> {
        let placement = &self.options.placement;
        let mut hosts: Vec<String> = placement
            .processes
            .iter()
            .map(|p| p.host.clone())
            .filter(|h| h != "local" && placement.ssh_host(h).is_none())
            .collect();
        hosts.sort();
        hosts.sort_unstable();
        hosts.dedup();
        hosts
    }

    /// Whether component `name` runs on another host than the launcher's.
    fn is_remote(&self, name: &str) -> bool {
        self.options
            .placement
            .host_of(name)
            .is_some_and(|host| host != "local")
    }

    /// A remote component's token went away: its host was unreachable for longer than the
    /// lease every session announces (the peer timeout), or it died. The other components of
    /// unreachable hosts go within moments: they are gathered for a second to name them all.
    fn unreachable(&self, first: String, rx: &mpsc::Receiver<LaunchEvent>) -> LaunchError {
        let mut components = vec![first];
        let until = Instant::now() + Duration::from_secs(1);
        while let Some(left) = until.checked_duration_since(Instant::now()) {
            match rx.recv_timeout(left) {
                Ok(LaunchEvent::Dead(name)) if self.is_remote(&name) => components.push(name),
                Ok(_) => {}
                Err(_) => break,
            }
        }
        components.sort_by_key(|c| self.options.graph.names().position(|n| n == c));
        let placement = &self.options.placement;
        let mut hosts: Vec<&str> = components
            .iter()
            .filter_map(|c| placement.host_of(c))
            .collect();
        hosts.sort_unstable();
        hosts.dedup();
        LaunchError::Unreachable {
            hosts: hosts.join(", "),
            components: components.join(", "),
            seconds: self.options.peer_timeout.as_secs_f64(),
        }
    }

    /// A trial's end, shown if it is the one due (the closing cycle of the next trial).
    fn on_trial(&mut self, bytes: &[u8]) {
        let key = &self.keys.trial;
        let steps = self.options.protocol.steps;
        match decode::<TrialEnd>(key, bytes) {
            Ok(end)
                if end.stamp.run_id == self.options.protocol.run_id
                    && (end.stamp.trial, end.stamp.step) == (self.next_trial, steps)
                    && end.stamp.closing =>
            {
                self.next_trial += 1;
                self.observer.on_trial(&end);
            }
            Ok(end) => self.dropped.count(format_args!(
                "`{key}`: trial {} step {} is not the end due (trial {})",
                end.stamp.trial, end.stamp.step, self.next_trial
            )),
            Err(e) => self.dropped.count(e),
        }
    }

    /// The run's report, if it is one of this run's length.
    fn on_report(&mut self, bytes: &[u8]) -> Phase<'a> {
        let trials = self.options.protocol.trials as usize;
        match decode::<RunReport>(&self.keys.report, bytes) {
            Ok(report) if report.trials.len() == trials => Phase::Draining {
                report,
                since: Instant::now(),
            },
            Ok(report) => {
                let key = &self.keys.report;
                let got = report.trials.len();
                self.dropped.count(format_args!(
                    "`{key}`: {got} trials, not the run's {trials}"
                ));
                Phase::Running
            }
            Err(e) => {
                self.dropped.count(e);
                Phase::Running
            }
        }
    }

    /// The launcher's gate and the trial end due, from the start or the checkpoint the run
    /// goes on from (after a restart or with `--resume`).
    fn restart_gate(&mut self) {
        let mut protocol = self.options.protocol.clone();
        protocol.resume = self.resume.clone().map(Box::new);
        self.gate.start(&protocol);
        self.next_trial = self.resume.as_ref().map_or(0, RunCheckpoint::trial);
    }

    /// An SMS output: counted and shown if it is the run's cycle due; in free-run, draining
    /// waits for quiet from now on.
    fn on_sms(&mut self, phase: Phase<'a>, bytes: &[u8]) -> Phase<'a> {
        match decode::<lida_core::Stamped<lida_core::SmsCycle>>(&self.keys.sms, bytes) {
            Ok(cycle) if self.gate.admit(0, &cycle.stamp, &self.keys.sms) => {
                self.outputs += 1;
                let trial = cycle.stamp.trial;
                if self.trial.is_none_or(|t| t < trial) {
                    self.trial = Some(trial);
                    if self.options.restart.checkpoints() {
                        let len = self.observer.trace_len();
                        self.keeper.on_trial_output(trial, len);
                    }
                }
                self.observer.on_sms(&cycle);
            }
            Ok(_) => return phase,
            Err(e) => {
                self.dropped.count(e);
                return phase;
            }
        }
        match (phase, &self.drain) {
            (Phase::Draining { report, .. }, Drain::FreeRun) => Phase::Draining {
                report,
                since: Instant::now(),
            },
            (phase, _) => phase,
        }
    }

    /// Every participant is up: starts the run (telling the nodes to wait for the recorder if
    /// its token is up).
    fn start(&mut self, recorder_alive: bool) -> Result<(), LaunchError> {
        self.observer
            .on_ready(self.endpoint, self.started.elapsed());
        let mut protocol = self.options.protocol.clone();
        if recorder_alive {
            protocol.wait_for.push("recorder".into());
        }
        if self.options.view.is_some() {
            protocol.wait_for.push("viewer".into());
        }
        protocol.checkpoints = self.options.restart.checkpoints();
        protocol.resume = self.resume.clone().map(Box::new);
        let run = protocol.run_id.as_str();
        self.session
            .put(crate::node::control_key(run, "start"), encode(&protocol))
            .wait()
            .map_err(|e| TransportError::declare("put", "control/start", e))?;
        Ok(())
    }

    /// `dead` died: every node stops, the trace rewinds to the newest complete checkpoint,
    /// the nodes start again and (once they are all up) go on from it.
    fn restart(
        &mut self,
        dead: &str,
        children: &mut Children,
        rx: &mpsc::Receiver<LaunchEvent>,
    ) -> Result<Phase<'a>, LaunchError> {
        let checkpoint = self.keeper.rewind(dead)?;
        let trial = checkpoint.as_ref().map_or(0, RunCheckpoint::trial);
        tracing::warn!("`{dead}` died: every node restarts, the run goes on from trial {trial}");
        children.kill_nodes();
        let run = self.options.protocol.run_id.as_str();
        let remote = self.remote_hosts();
        if !remote.is_empty() {
            // Nodes on other hosts are not the launcher's to kill: still running, they stop
            // when told; gone (their host apart longer than the peer timeout), they are gone.
            let stop = crate::node::control_key(run, "stop");
            let _ = self.session.put(stop, Vec::<u8>::new()).wait();
            eprintln!(
                "waiting up to {:.0} s for the components on {} to start again (the commands \
                 printed at the start)",
                self.options.ready_timeout.as_secs_f64(),
                remote.join(", ")
            );
        }
        self.wait_until_gone(rx);
        if let Err(e) = lida_transport::frames::cleanup_stale() {
            tracing::warn!("iceoryx2 cleanup: {e}");
        }
        let mark = Rewind {
            trial,
            component: dead,
        };
        let _ = self
            .session
            .put(
                crate::node::control_key(run, lida_graph::graph::REWIND),
                encode(&mark),
            )
            .wait();
        self.observer
            .rewind(trial, checkpoint.as_ref().and_then(|c| c.trace_len));
        self.outputs = checkpoint
            .as_ref()
            .map_or(0, |c| cycles_before(&self.options.protocol, c));
        self.trial = None;
        self.resume = checkpoint;
        self.restart_gate();
        children.respawn_nodes()?;
        self.deadline = Instant::now() + self.options.ready_timeout;
        Ok(Phase::Starting {
            waiting: self.options.graph.names().collect(),
            recorder_alive: self.alive.contains("recorder"),
        })
    }

    /// Waits (up to 10 s) until no component's token is up, dropping what the killed nodes
    /// sent meanwhile.
    fn wait_until_gone(&mut self, rx: &mpsc::Receiver<LaunchEvent>) {
        let deadline = Instant::now() + Duration::from_secs(10);
        let names: Vec<&str> = self.options.graph.names().collect();
        while names.iter().any(|n| self.alive.contains(*n)) && Instant::now() < deadline {
            match rx.recv_timeout(Duration::from_millis(50)) {
                Ok(LaunchEvent::Dead(name)) => {
                    self.alive.remove(&name);
                }
                Ok(LaunchEvent::Alive(name)) => {
                    self.alive.insert(name);
                }
                Ok(_) | Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => return,
            }
        }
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

/// The recorder's token went away: the run goes on without it. A recorder that died holds
/// shared-memory subscriptions whose full buffers would block the run's publishers: removing
/// the dead node disconnects them. Gone before the start, the nodes are not told to wait for
/// it.
fn recorder_gone(phase: Phase<'_>) -> Phase<'_> {
    tracing::warn!("the recorder is gone; the run goes on without it");
    if let Err(e) = lida_transport::frames::cleanup_stale() {
        tracing::warn!("iceoryx2 cleanup: {e}");
    }
    match phase {
        Phase::Starting { waiting, .. } => Phase::Starting {
            waiting,
            recorder_alive: false,
        },
        phase => phase,
    }
}
