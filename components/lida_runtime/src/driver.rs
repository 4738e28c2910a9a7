//! The run protocol as one pure state machine: `trials` trials of `steps` steps, the world reset
//! at each trial, `steps + 1` sensory cycles per trial (the last one, the closing cycle, senses
//! and learns only), stamps from [`Protocol::stamp`] at virtual time cycles × `step_ns`, and
//! the [`ReportBuilder`] accounting of every cycle and trial.
//!
//! It knows no world, no transport and no clock: it tells its caller what to do next
//! ([`Action`]) and is told what a cycle produced ([`Outcome`]). `lida run` (in process), the
//! lockstep environment node (stepped by the SMS's outputs) and free-run (stepped by the wall
//! clock) all drive it, so the three cannot disagree on the protocol.
//!
//! # States and transitions
//!
//! (`next` is [`next_action`](ProtocolDriver::next_action), and what it says.)
//!
//! ```text
//!             next: ResetWorld           next: Sense(stamp)
//! TrialStart ──────────────────▶ Ready ─────────────────────▶ InFlight ◀── account (free-run)
//!   ▲   │ (trial == trials)        ▲                             │
//!   │   └─ next: Finished ─▶ Done  │ next: Apply                 │ outcome (lockstep)
//!   │                              │                             │ or end_cycle (free-run)
//!   │                              └──────── Applying ◀──────────┤ (not closing)
//!   │ end_trial(metrics)                                         │ (closing)
//!   └────────── EndingTrial ◀── next: EndTrial ── Closing ◀──────┘
//! ```
//!
//! - `TrialStart { trial }`: `next` starts the trial's accounting and says
//!   [`Action::ResetWorld`]; once every trial ran, it says [`Action::Finished`] (and keeps
//!   saying it in `Done`).
//! - `Ready { trial, step }`: `next` stamps the cycle, counts it, and says [`Action::Sense`].
//! - `InFlight`: the cycle's outcome is awaited. Lockstep: [`outcome`](ProtocolDriver::outcome)
//!   with the outcome of exactly this cycle (another one is [`DriverError::OutOfStep`]).
//!   Free-run: [`account`](ProtocolDriver::account) for every SMS output that arrives, of
//!   whatever cycle, then [`end_cycle`](ProtocolDriver::end_cycle) when the step's time is up;
//!   the newest command of the current trial is the one applied.
//! - `Applying`: `next` says [`Action::Apply`] and the next cycle is ready.
//! - `Closing`: `next` says [`Action::EndTrial`]; then [`end_trial`](ProtocolDriver::end_trial)
//!   with the world's metrics closes the trial's report.
//!
//! A call that does not fit the state is an error ([`DriverError`]) and changes nothing.

use crate::report::ReportBuilder;
use crate::run::{Protocol, RunReport, TrialReport};
use lida_core::{RewardEvent, SmsCycle, Stamp, Stamped};
use lida_environment::TrialMetrics;

/// What the caller of a [`ProtocolDriver`] does next.
#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    /// Reset the world (and tell the agent's modules) for trial `trial`.
    ResetWorld {
        /// The trial that starts.
        trial: u32,
    },
    /// Sense the world with this stamp and run the cognitive cycle on the frame; then report
    /// what it produced ([`ProtocolDriver::outcome`], or in free-run
    /// [`ProtocolDriver::account`] and [`ProtocolDriver::end_cycle`]).
    Sense(Stamp),
    /// Step the world with `command` (`None`: the motors idle).
    Apply {
        /// The cycle that chose the command.
        stamp: Stamp,
        /// Index of the command in the world's command list.
        command: Option<usize>,
    },
    /// The trial's closing cycle is over: hand the world's metrics to
    /// [`ProtocolDriver::end_trial`].
    EndTrial {
        /// The closing cycle.
        stamp: Stamp,
    },
    /// Every trial ran: [`ProtocolDriver::finish`] gives the report.
    Finished,
}

/// What one cognitive cycle produced, as the protocol needs it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outcome<'a> {
    /// The cycle it answers.
    pub stamp: &'a Stamp,
    /// Whether the Global Workspace broadcast in this cycle.
    pub broadcast: bool,
    /// The reward the previous command earned (cued by this cycle's broadcast).
    pub reward: Option<&'a RewardEvent>,
    /// The command chosen (its index in the world's command list).
    pub command: Option<usize>,
    /// The attention codelet whose coalition won this cycle's broadcast.
    pub codelet: Option<&'a str>,
}

impl<'a> Outcome<'a> {
    /// The outcome the SMS's output `sms` of the cycle `stamp` says.
    pub fn of(stamp: &'a Stamp, sms: &'a SmsCycle) -> Self {
        Self {
            stamp,
            broadcast: sms.broadcast,
            reward: sms.reward.as_ref(),
            command: sms.command.as_ref().map(|c| c.command),
            codelet: sms.codelet.as_deref(),
        }
    }
}

impl<'a> From<&'a Stamped<SmsCycle>> for Outcome<'a> {
    fn from(stamped: &'a Stamped<SmsCycle>) -> Self {
        Self::of(&stamped.stamp, &stamped.body)
    }
}

/// A call that does not fit the driver's state.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum DriverError {
    /// An outcome of another cycle than the one in flight (lockstep).
    #[error(
        "an outcome for trial {trial} step {step} while waiting for trial {awaited_trial} step {awaited_step}"
    )]
    OutOfStep {
        /// The outcome's trial.
        trial: u32,
        /// The outcome's step.
        step: u32,
        /// The trial of the cycle in flight.
        awaited_trial: u32,
        /// The step of the cycle in flight.
        awaited_step: u32,
    },
    /// A call after every trial ran.
    #[error("`{call}` after the run's end")]
    AfterEnd {
        /// The method called.
        call: &'static str,
    },
    /// A call the state does not expect (e.g. `next_action` while a cycle's outcome is
    /// awaited).
    #[error("`{call}` while the driver {state}")]
    OutOfOrder {
        /// The method called.
        call: &'static str,
        /// What the driver is waiting for.
        state: &'static str,
    },
}

/// Where the protocol is (see the module's documentation for the transitions).
#[derive(Clone, Debug, PartialEq)]
enum State {
    /// Trial `trial` is to start (or, at `trials`, the run is over).
    TrialStart { trial: u32 },
    /// The world is ready for cycle `step` of `trial`.
    Ready { trial: u32, step: u32 },
    /// The cycle `stamp` was sensed; its outcome is awaited. `command`: the newest command
    /// accounted for it so far.
    InFlight {
        stamp: Stamp,
        command: Option<usize>,
    },
    /// The cycle `stamp` is over; its command is to be applied.
    Applying {
        stamp: Stamp,
        command: Option<usize>,
    },
    /// The closing cycle `stamp` is over; the trial is to end.
    Closing { stamp: Stamp },
    /// The caller was told the trial ended; its world metrics are awaited.
    EndingTrial { trial: u32 },
    /// Every trial ran.
    Done,
}

impl State {
    /// What the state waits for, for errors.
    fn describe(&self) -> &'static str {
        match self {
            State::TrialStart { .. } => "has a trial to start",
            State::Ready { .. } => "has a cycle to sense",
            State::InFlight { .. } => "awaits a cycle's outcome",
            State::Applying { .. } => "has a command to apply",
            State::Closing { .. } => "has a trial to end",
            State::EndingTrial { .. } => "awaits the trial's metrics",
            State::Done => "is done",
        }
    }
}

/// The run protocol, driven by its caller one [`Action`] at a time.
#[derive(Clone, Debug)]
pub struct ProtocolDriver {
    protocol: Protocol,
    step_ns: u64,
    cycles: u64,
    report: ReportBuilder,
    state: State,
}

impl ProtocolDriver {
    /// A run under `protocol`, each step lasting `step_ns` of virtual time, whose report
    /// tracks the FSM at index `tracked`.
    pub fn new(protocol: Protocol, step_ns: u64, tracked: usize) -> Self {
        let mut report = ReportBuilder::new(tracked, protocol.sample_every, protocol.trials);
        report.count_wins(&protocol.codelets);
        Self {
            protocol,
            step_ns,
            cycles: 0,
            report,
            state: State::TrialStart { trial: 0 },
        }
    }

    /// A run under `protocol` that goes on from a checkpoint taken at the start of
    /// `state.trial` ([`ProtocolDriver::checkpoint`]): the next action resets the world for
    /// that trial, and the report goes on from the trials before it.
    pub fn resume(protocol: Protocol, step_ns: u64, state: crate::checkpoint::DriverState) -> Self {
        Self {
            protocol,
            step_ns,
            cycles: state.cycles,
            report: state.report,
            state: State::TrialStart { trial: state.trial },
        }
    }

    /// The protocol it drives.
    pub fn protocol(&self) -> &Protocol {
        &self.protocol
    }

    /// The trial whose world was just reset, if no cycle of it was sensed yet.
    pub(crate) fn trial_start(&self) -> Option<u32> {
        match self.state {
            State::Ready { trial, step: 0 } => Some(trial),
            _ => None,
        }
    }

    /// Cycles sensed so far.
    pub(crate) fn cycles(&self) -> u64 {
        self.cycles
    }

    /// The accounting so far.
    pub(crate) fn report_builder(&self) -> &ReportBuilder {
        &self.report
    }

    /// What to do next; see [`Action`].
    pub fn next_action(&mut self) -> Result<Action, DriverError> {
        let state = std::mem::replace(&mut self.state, State::Done);
        let (state, action) = match state {
            State::TrialStart { trial } if trial >= self.protocol.trials => {
                (State::Done, Action::Finished)
            }
            State::TrialStart { trial } => {
                self.report.start_trial();
                (
                    State::Ready { trial, step: 0 },
                    Action::ResetWorld { trial },
                )
            }
            State::Ready { trial, step } => {
                let virtual_ns = self.cycles.saturating_mul(self.step_ns);
                let stamp = self.protocol.stamp(trial, step, virtual_ns);
                self.cycles += 1;
                let in_flight = State::InFlight {
                    stamp: stamp.clone(),
                    command: None,
                };
                (in_flight, Action::Sense(stamp))
            }
            State::Applying { stamp, command } => {
                let ready = State::Ready {
                    trial: stamp.trial,
                    step: stamp.step + 1,
                };
                (ready, Action::Apply { stamp, command })
            }
            State::Closing { stamp } => {
                let trial = stamp.trial;
                (State::EndingTrial { trial }, Action::EndTrial { stamp })
            }
            State::Done => (State::Done, Action::Finished),
            waiting @ (State::InFlight { .. } | State::EndingTrial { .. }) => {
                let error = DriverError::OutOfOrder {
                    call: "next_action",
                    state: waiting.describe(),
                };
                self.state = waiting;
                return Err(error);
            }
        };
        self.state = state;
        Ok(action)
    }

    /// Lockstep: the outcome of the cycle in flight. It is accounted and ends the cycle.
    pub fn outcome(&mut self, outcome: Outcome<'_>) -> Result<(), DriverError> {
        let State::InFlight { stamp, .. } = &self.state else {
            return Err(self.unexpected("outcome"));
        };
        if (outcome.stamp.trial, outcome.stamp.step) != (stamp.trial, stamp.step) {
            return Err(DriverError::OutOfStep {
                trial: outcome.stamp.trial,
                step: outcome.stamp.step,
                awaited_trial: stamp.trial,
                awaited_step: stamp.step,
            });
        }
        self.report.cycle(stamp, &outcome);
        self.state = match std::mem::replace(&mut self.state, State::Done) {
            State::InFlight { stamp, .. } if stamp.closing => State::Closing { stamp },
            State::InFlight { stamp, .. } => State::Applying {
                stamp,
                command: outcome.command,
            },
            other => other,
        };
        Ok(())
    }

    /// Free-run: an outcome that arrived while a cycle is in flight, of whatever cycle. It is
    /// accounted (with its own stamp); its command, if of the current trial, becomes the one
    /// to apply.
    pub fn account(&mut self, outcome: Outcome<'_>) -> Result<(), DriverError> {
        self.in_flight("account")?;
        self.report.cycle(outcome.stamp, &outcome);
        if let State::InFlight { stamp, command } = &mut self.state
            && stamp.trial == outcome.stamp.trial
            && outcome.command.is_some()
        {
            *command = outcome.command;
        }
        Ok(())
    }

    /// Free-run: the step's time is up; the cycle in flight ends with the newest command
    /// accounted during it.
    pub fn end_cycle(&mut self) -> Result<(), DriverError> {
        self.in_flight("end_cycle")?;
        self.state = match std::mem::replace(&mut self.state, State::Done) {
            State::InFlight { stamp, .. } if stamp.closing => State::Closing { stamp },
            State::InFlight { stamp, command } => State::Applying { stamp, command },
            other => other,
        };
        Ok(())
    }

    /// The trial ended with these world metrics; returns its report.
    pub fn end_trial(&mut self, metrics: TrialMetrics) -> Result<&TrialReport, DriverError> {
        let State::EndingTrial { trial } = self.state else {
            return Err(self.unexpected("end_trial"));
        };
        self.state = State::TrialStart { trial: trial + 1 };
        Ok(self.report.end_trial(trial, metrics))
    }

    /// The report so far (all of it once [`Action::Finished`] was said).
    pub fn report(&self) -> &RunReport {
        self.report.report()
    }

    /// The report, taking it.
    pub fn finish(self) -> RunReport {
        self.report.finish()
    }

    /// Whether a cycle is in flight, or why `call` does not fit.
    fn in_flight(&self, call: &'static str) -> Result<(), DriverError> {
        match &self.state {
            State::InFlight { .. } => Ok(()),
            _ => Err(self.unexpected(call)),
        }
    }

    fn unexpected(&self, call: &'static str) -> DriverError {
        match self.state {
            State::Done => DriverError::AfterEnd { call },
            _ => DriverError::OutOfOrder {
                call,
                state: self.state.describe(),
            },
        }
    }
}

#[cfg(test)]
mod tests;
