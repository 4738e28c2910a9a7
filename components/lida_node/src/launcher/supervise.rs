//! Supervising a launched run as a pure state machine: [`Supervisor::on`] takes what the
//! launcher heard ([`Event`], with the time it is) and says what to do ([`Command`]); it knows
//! no bus, process or clock, so its table tests below cover every rule. `follow.rs` feeds it
//! and carries out its commands.
//!
//! Who is in the run is a closed set ([`Participant`]): the graph's components, the recorder
//! and the viewer the launcher started, and the launcher. Every other token under
//! `lida/<run>/alive/` (a `lida topic`, a hand-started observer, a stranger) is ignored and
//! counted; it can neither start nor stop the run.
//!
//! ```text
//!   Starting ──every participant up──▶ Running ──report──▶ Draining ──outputs in──▶ Finish
//!      │  ▲                              │  │
//!      │  └─────── Respawn ◀── Stopping ◀┘  └── a component died / failed / stalled ──▶ Fail
//!      └── not up in time, recorder exited ──▶ Fail           (with --restart: Stopping)
//! ```

use super::{LAUNCHER, LaunchError, RECORDER, VIEWER};
use lida_graph::Graph;
use lida_runtime::RunReport;
use std::collections::{BTreeMap, BTreeSet};
use std::time::{Duration, Instant};

/// How long a failure waits for what explains it: the component's own words (its
/// `@failure`), the other components of an unreachable host.
const EXPLAIN: Duration = Duration::from_secs(1);

/// How long a restart waits for the killed components' tokens to go.
const STOPPING: Duration = Duration::from_secs(10);

/// A participant of a launched run, by its liveliness token's name.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(super) enum Participant {
    /// A component of the graph (built-in or external), by instance name.
    Component(String),
    /// The recorder the launcher started (`--record`).
    Recorder,
    /// The viewer the launcher started (`--view`).
    Viewer,
    /// The launcher itself.
    Launcher,
}

impl Participant {
    /// Who the token `name` stands for in a run of `graph` that started a recorder (`record`)
    /// and a viewer (`view`); `None`: not a participant (ignored).
    pub(super) fn of(name: &str, graph: &Graph, record: bool, view: bool) -> Option<Self> {
        match name {
            LAUNCHER => Some(Self::Launcher),
            RECORDER if record => Some(Self::Recorder),
            VIEWER if view => Some(Self::Viewer),
            _ if graph.instance(name).is_some() => Some(Self::Component(name.to_owned())),
            _ => None,
        }
    }

    /// Its token's name.
    pub(super) fn name(&self) -> &str {
        match self {
            Self::Component(name) => name,
            Self::Recorder => RECORDER,
            Self::Viewer => VIEWER,
            Self::Launcher => LAUNCHER,
        }
    }
}

/// When a run whose report is in is over. The report comes from the environment, the SMS's
/// outputs from the SMS: no order holds between two publishers, so the last outputs may arrive
/// after the report. In lockstep the launcher knows how many there are; in free-run it waits
/// for a quiet moment.
#[derive(Clone, Copy, Debug)]
pub(super) enum Drain {
    /// Until every one of `expected` outputs is seen, or 5 s after the report.
    Lockstep {
        /// The run's SMS outputs (trials × (steps + 1)).
        expected: u64,
    },
    /// Until 200 ms pass without an output.
    FreeRun,
}

/// What the supervisor is told of the run, once.
#[derive(Clone, Debug)]
pub(super) struct Plan {
    /// The graph's components, in its order.
    pub components: Vec<String>,
    /// Those on other hosts than the launcher's, with their hosts.
    pub remote: BTreeMap<String, String>,
    /// A recorder was started (the run waits for it).
    pub record: bool,
    /// A viewer was started (the run waits for it).
    pub view: bool,
    /// A component that dies is restarted (`--restart`).
    pub restart: bool,
    /// How long participants may take to come up.
    pub ready_timeout: Duration,
    /// How long a run may make no progress (`ZERO`: never; free-run: never).
    pub stall_timeout: Duration,
    /// How peers' leases last (for the unreachable error).
    pub peer_timeout: Duration,
    /// When the run is over after the report.
    pub drain: Drain,
}

/// What the launcher heard.
#[derive(Debug)]
pub(super) enum Event {
    /// A participant's token appeared.
    Alive(Participant),
    /// A participant's token went away.
    Dead(Participant),
    /// A token of someone who is not a participant appeared.
    Stranger,
    /// A child process of components exited (`components`: comma-separated).
    Exited {
        /// Its components.
        components: String,
        /// Its exit status.
        status: String,
    },
    /// The recorder's process exited.
    RecorderExited(String),
    /// A component said why it failed.
    Failed {
        /// Which.
        component: String,
        /// Its error.
        error: String,
    },
    /// An SMS output of the run (the cycle due).
    Output,
    /// A trial's end (the one due).
    TrialEnd,
    /// The run's report (one of the run's length).
    Report(RunReport),
    /// Time passed.
    Tick,
}

/// What the launcher does.
#[derive(Debug)]
pub(super) enum Command {
    /// Every participant is up: start the run (telling the nodes to wait for the recorder's
    /// token if `recorder` is up).
    Start {
        /// The recorder's token is up.
        recorder: bool,
    },
    /// `dead` died and the run restarts: rewind to the newest checkpoint and kill every node.
    KillNodes {
        /// Who died.
        dead: String,
    },
    /// The killed nodes are gone: start them again (they go on from the checkpoint).
    Respawn,
    /// A participant that reads shared memory died: its dead iceoryx2 node must go, or its
    /// full buffers block the run's publishers.
    RemoveDeadShmNodes,
    /// Say this to the user.
    Warn(String),
    /// A message that is not the run's (counted as dropped).
    Dropped(&'static str),
    /// The run made no progress for the stall timeout: ask what it waits for, and fail.
    Stalled,
    /// The run is over.
    Finish(RunReport),
    /// The run failed.
    Fail(LaunchError),
}

/// Where the run is.
#[derive(Debug)]
enum Phase {
    /// Waiting for these participants' tokens, until `deadline`.
    Starting {
        waiting: BTreeSet<Participant>,
        deadline: Instant,
    },
    /// Started; the report has not come.
    Running { progressed: Instant },
    /// The report is in; the last SMS outputs may still be on their way.
    Draining { report: RunReport, since: Instant },
    /// A restart: waiting (until `until`) for the killed components' tokens to go.
    Stopping { until: Instant },
    /// Failing with `error`, gathering for a moment what explains it.
    Failing { error: LaunchError, until: Instant },
    /// Finished or failed.
    Over,
}

/// The launcher's supervision of one run.
#[derive(Debug)]
pub(super) struct Supervisor {
    plan: Plan,
    phase: Phase,
    alive: BTreeSet<Participant>,
    /// SMS outputs seen (counting those before a checkpoint gone on from).
    outputs: u64,
    /// Tokens ignored: not participants.
    strangers: u64,
    /// The launched recorder died during the run: its recording misses the rest.
    recording_lost: bool,
}

impl Supervisor {
    /// The supervision of a run about to start at `now`, `outputs` SMS outputs in (those of
    /// the trials before a checkpoint resumed from).
    pub(super) fn new(plan: Plan, outputs: u64, now: Instant) -> Self {
        let mut waiting: BTreeSet<Participant> = plan
            .components
            .iter()
            .map(|c| Participant::Component(c.clone()))
            .collect();
        if plan.record {
            waiting.insert(Participant::Recorder);
        }
        if plan.view {
            waiting.insert(Participant::Viewer);
        }
        let deadline = now + plan.ready_timeout;
        Self {
            plan,
            phase: Phase::Starting { waiting, deadline },
            alive: BTreeSet::new(),
            outputs,
            strangers: 0,
            recording_lost: false,
        }
    }

    /// Whether the run is under way (its outputs and checkpoints count).
    pub(super) fn running(&self) -> bool {
        matches!(self.phase, Phase::Running { .. } | Phase::Draining { .. })
    }

    /// Tokens ignored so far: not the run's participants.
    pub(super) fn strangers(&self) -> u64 {
        self.strangers
    }

    /// Whether the launched recorder died during the run.
    pub(super) fn recording_lost(&self) -> bool {
        self.recording_lost
    }

    /// The nodes were started again after a restart, `outputs` SMS outputs in (those before
    /// the checkpoint gone on from): they must all come up by `ready_timeout` from `now`.
    pub(super) fn respawned(&mut self, outputs: u64, now: Instant) {
        self.outputs = outputs;
        let waiting = self.plan.components.iter().cloned();
        self.phase = Phase::Starting {
            waiting: waiting.map(Participant::Component).collect(),
            deadline: now + self.plan.ready_timeout,
        };
    }

    /// What to do after `event`, heard at `now`.
    pub(super) fn on(&mut self, event: Event, now: Instant) -> Vec<Command> {
        let phase = std::mem::replace(&mut self.phase, Phase::Over);
        let (phase, commands) = match (phase, event) {
            (Phase::Over, _) => (Phase::Over, Vec::new()),
            (phase, Event::Stranger) => {
                self.strangers += 1;
                (phase, Vec::new())
            }
            (phase, Event::Alive(p)) => self.on_alive(phase, p, now),
            (phase, Event::Dead(p)) if !self.alive.remove(&p) => (phase, Vec::new()),
            (phase, Event::Dead(p)) => self.on_dead(phase, p, now),
            (phase, Event::Tick) => self.on_tick(phase, now),
            (phase, event) => self.on_run(phase, event, now),
        };
        self.phase = phase;
        commands
    }

    fn on_alive(&mut self, phase: Phase, p: Participant, now: Instant) -> (Phase, Vec<Command>) {
        self.alive.insert(p.clone());
        match phase {
            Phase::Starting {
                mut waiting,
                deadline,
            } => {
                waiting.remove(&p);
                if !waiting.is_empty() {
                    return (Phase::Starting { waiting, deadline }, Vec::new());
                }
                let recorder = self.alive.contains(&Participant::Recorder);
                let start = Command::Start { recorder };
                (Phase::Running { progressed: now }, vec![start])
            }
            phase => (phase, Vec::new()),
        }
    }

    fn on_dead(&mut self, phase: Phase, p: Participant, now: Instant) -> (Phase, Vec<Command>) {
        match (phase, p) {
            (phase, Participant::Launcher) => (phase, Vec::new()),
            (phase @ Phase::Stopping { .. }, Participant::Component(_)) => self.stopped(phase, now),
            (Phase::Failing { error, until }, Participant::Component(c)) => (
                Phase::Failing {
                    error: self.gather(error, c),
                    until,
                },
                Vec::new(),
            ),
            (phase, Participant::Component(c)) => {
                self.component_gone(phase, c, "its liveliness token went away".into(), true, now)
            }
            (phase, Participant::Recorder) => {
                self.recording_lost |=
                    matches!(phase, Phase::Running { .. } | Phase::Draining { .. });
                let warn = Command::Warn(
                    "the recorder died: the recording misses the rest of the run, which goes on \
                     (the launch exits with an error at its end)"
                        .into(),
                );
                (phase, vec![warn, Command::RemoveDeadShmNodes])
            }
            (phase, Participant::Viewer) => {
                let warn = Command::Warn("the viewer is gone; the run goes on".into());
                (phase, vec![warn, Command::RemoveDeadShmNodes])
            }
        }
    }

    /// Component(s) `components` died (`status`): restart, or fail once explained.
    fn component_gone(
        &mut self,
        phase: Phase,
        components: String,
        status: String,
        token_lost: bool,
        now: Instant,
    ) -> (Phase, Vec<Command>) {
        let first = components.split(',').next().unwrap_or_default().to_owned();
        // A token lost on another host may be its link, not its death; a process of ours that
        // exited (an ssh session included) says why in its status.
        let remote = self.plan.remote.get(&first).filter(|_| token_lost);
        if let Some(host) = remote.filter(|_| !self.plan.restart) {
            let error = LaunchError::Unreachable {
                hosts: host.clone(),
                components: first,
                seconds: self.plan.peer_timeout.as_secs_f64(),
            };
            let until = now + EXPLAIN;
            return (Phase::Failing { error, until }, Vec::new());
        }
        if self.plan.restart {
            let warn = Command::Warn(format!("`{components}` died ({status})"));
            let kill = Command::KillNodes { dead: first };
            return (
                Phase::Stopping {
                    until: now + STOPPING,
                },
                vec![warn, kill],
            );
        }
        drop(phase);
        let error = LaunchError::ComponentDied {
            component: components,
            status,
        };
        (
            Phase::Failing {
                error,
                until: now + EXPLAIN,
            },
            Vec::new(),
        )
    }

    /// A failing run heard that `component` went too: another unreachable component joins
    /// the error.
    fn gather(&self, error: LaunchError, component: String) -> LaunchError {
        match error {
            LaunchError::Unreachable {
                components,
                seconds,
                ..
            } if self.plan.remote.contains_key(&component) => {
                let mut all: Vec<&str> = components.split(", ").collect();
                all.push(&component);
                all.sort_by_key(|c| self.plan.components.iter().position(|n| n == c));
                let mut hosts: Vec<&str> = all
                    .iter()
                    .filter_map(|c| self.plan.remote.get(*c).map(String::as_str))
                    .collect();
                hosts.sort_unstable();
                hosts.dedup();
                LaunchError::Unreachable {
                    hosts: hosts.join(", "),
                    components: all.join(", "),
                    seconds,
                }
            }
            error => error,
        }
    }

    /// A restart's killed component went; once none is up, the nodes start again.
    fn stopped(&mut self, phase: Phase, now: Instant) -> (Phase, Vec<Command>) {
        let up = self
            .alive
            .iter()
            .any(|p| matches!(p, Participant::Component(_)));
        match phase {
            Phase::Stopping { until } if up && now < until => (Phase::Stopping { until }, vec![]),
            // `respawned` sets the next phase.
            _ => (Phase::Over, vec![Command::Respawn]),
        }
    }

    fn on_tick(&mut self, phase: Phase, now: Instant) -> (Phase, Vec<Command>) {
        match phase {
            Phase::Starting { waiting, deadline } if now > deadline => {
                let missing: Vec<&str> = waiting.iter().map(Participant::name).collect();
                let error = LaunchError::NotReady {
                    seconds: self.plan.ready_timeout.as_secs_f64(),
                    missing: missing.join(", "),
                };
                (Phase::Over, vec![Command::Fail(error)])
            }
            Phase::Running { progressed }
                if !self.plan.stall_timeout.is_zero()
                    && matches!(self.plan.drain, Drain::Lockstep { .. })
                    && now.duration_since(progressed) > self.plan.stall_timeout =>
            {
                (Phase::Over, vec![Command::Stalled])
            }
            Phase::Draining { report, since } => self.drain(report, since, now),
            phase @ Phase::Stopping { .. } => self.stopped(phase, now),
            Phase::Failing { error, until } if now >= until => {
                (Phase::Over, vec![Command::Fail(error)])
            }
            phase => (phase, Vec::new()),
        }
    }

    /// Draining: over once every output is in (lockstep; or 5 s after the report) or after
    /// 200 ms without one (free-run).
    fn drain(&self, report: RunReport, since: Instant, now: Instant) -> (Phase, Vec<Command>) {
        let quiet = now.duration_since(since);
        let (over, warn) = match self.plan.drain {
            Drain::Lockstep { expected } if self.outputs >= expected => (true, None),
            Drain::Lockstep { expected } if quiet > Duration::from_secs(5) => (
                true,
                Some(format!(
                    "saw {} of the run's {expected} SMS outputs: the trace and progress miss \
                     the rest",
                    self.outputs
                )),
            ),
            Drain::Lockstep { .. } => (false, None),
            Drain::FreeRun => (quiet > Duration::from_millis(200), None),
        };
        if !over {
            return (Phase::Draining { report, since }, Vec::new());
        }
        let mut commands: Vec<Command> = warn.map(Command::Warn).into_iter().collect();
        commands.push(Command::Finish(report));
        (Phase::Over, commands)
    }

    /// The run's own events: exits, failures, outputs, trial ends, the report.
    fn on_run(&mut self, phase: Phase, event: Event, now: Instant) -> (Phase, Vec<Command>) {
        match (phase, event) {
            (Phase::Starting { .. }, Event::RecorderExited(status)) => {
                let error = LaunchError::RecorderFailed { status };
                (Phase::Over, vec![Command::Fail(error)])
            }
            (phase, Event::RecorderExited(_)) => (phase, Vec::new()),
            (Phase::Failing { error, until }, Event::Exited { status, .. }) => {
                let error = match error {
                    LaunchError::ComponentDied { component, .. } => {
                        LaunchError::ComponentDied { component, status }
                    }
                    error => error,
                };
                (Phase::Failing { error, until }, Vec::new())
            }
            (phase @ Phase::Stopping { .. }, Event::Exited { .. }) => (phase, Vec::new()),
            (phase, Event::Exited { components, status }) => {
                self.component_gone(phase, components, status, false, now)
            }
            // A restart-enabled run restarts when the component's token goes.
            (phase, Event::Failed { .. }) if self.plan.restart => (phase, Vec::new()),
            (_, Event::Failed { component, error }) => {
                let error = LaunchError::ComponentFailed { component, error };
                (Phase::Over, vec![Command::Fail(error)])
            }
            (Phase::Running { .. }, Event::Output) => {
                self.outputs += 1;
                (Phase::Running { progressed: now }, Vec::new())
            }
            (Phase::Running { .. }, Event::TrialEnd) => {
                (Phase::Running { progressed: now }, Vec::new())
            }
            (Phase::Draining { report, since }, Event::Output) => {
                self.outputs += 1;
                let since = match self.plan.drain {
                    Drain::FreeRun => now,
                    Drain::Lockstep { .. } => since,
                };
                self.drain(report, since, now)
            }
            (Phase::Running { .. }, Event::Report(report)) => {
                (Phase::Draining { report, since: now }, Vec::new())
            }
            (phase, Event::Report(_)) => {
                let why = "a report before the start or after the run's";
                (phase, vec![Command::Dropped(why)])
            }
            (phase, _) => (phase, Vec::new()),
        }
    }
}

#[cfg(test)]
mod tests;
