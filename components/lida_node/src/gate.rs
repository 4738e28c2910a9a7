//! Which messages a node takes from the bus. Anyone who may put under `lida/<run>/**` can send
//! garbage, messages stamped for another run, or well-formed messages stamped for a cycle that
//! is not the one due (a replay, a guess). A [`Gate`] per node keeps, on each input, only the
//! message of the cycle due next there (lockstep: one message per port per cycle, FIFO per
//! publisher, so the due cycle is known exactly), or in free-run only a later cycle than the last
//! one taken; everything else is dropped and counted, never fatal. A message stamped exactly for
//! the cycle due is indistinguishable from the real one: only the router's access control
//! (docs/distributed.md) keeps such a writer out.

use crate::node::Sink;
use lida_core::Stamp;
use lida_runtime::Protocol;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

/// How many messages an input may hold before the start: in lockstep at most one real one can
/// arrive before a node has run its first cycle, so a full queue is a stranger's.
pub(crate) const HELD_BEFORE_START: usize = 1024;

/// Messages dropped by one node (undecodable, another run's, out of step), shared by its
/// subscribers' callbacks; it also rate-limits the log of drops.
#[derive(Clone, Debug, Default)]
pub(crate) struct Dropped(Arc<AtomicU64>);

impl Dropped {
    /// One more message dropped, for `why` (logged for the first ten, then every 10,000th).
    pub(crate) fn count(&self, why: impl std::fmt::Display) {
        let n = self.0.fetch_add(1, Ordering::Relaxed) + 1;
        if n <= 10 {
            tracing::error!("dropped a message: {why}");
        } else if n.is_multiple_of(10_000) {
            tracing::error!("dropped {n} messages so far; the latest: {why}");
        }
    }

    /// How many so far.
    pub(crate) fn total(&self) -> u64 {
        self.0.load(Ordering::Relaxed)
    }
}

/// The run a gate admits for, once started.
#[derive(Clone, Debug)]
struct Plan {
    trials: u32,
    steps: u32,
    free_run: bool,
}

/// The stamps a node admits on each of its inputs.
#[derive(Debug)]
pub(crate) struct Gate {
    run: String,
    plan: Option<Plan>,
    /// Per input: lockstep, the (trial, step) due next; free-run, the last one taken.
    cursor: Vec<Option<(u32, u32)>>,
    /// Before the start: hold messages of the run (`true`), or drop them.
    hold: bool,
    dropped: Dropped,
}

impl Gate {
    /// The gate of a node of `run` with `inputs` inputs. Before the start it holds messages of
    /// `run` for later (`hold`), or drops them.
    pub(crate) fn new(run: &str, inputs: usize, hold: bool, dropped: Dropped) -> Self {
        Self {
            run: run.to_owned(),
            plan: None,
            cursor: vec![None; inputs],
            hold,
            dropped,
        }
    }

    /// The run started with `protocol`: from now on each input admits its cycles in order,
    /// from the first of the trial it goes on from (0, or a checkpoint's after a restart).
    pub(crate) fn start(&mut self, protocol: &Protocol) {
        let free_run = protocol.free_run.is_some();
        self.plan = Some(Plan {
            trials: protocol.trials,
            steps: protocol.steps,
            free_run,
        });
        let trial = protocol.resume.as_ref().map_or(0, |c| c.trial());
        let first = (!free_run).then_some((trial, 0));
        self.cursor.iter_mut().for_each(|c| *c = first);
    }

    /// A message on `key` did not fit in its input's queue before the start.
    pub(crate) fn drop_held(&self, key: &str) {
        self.dropped.count(format_args!(
            "`{key}`: {HELD_BEFORE_START} messages held before the start"
        ));
    }

    /// Lockstep, once started: the (trial, step) input `index` takes next (`None` before the
    /// start, in free-run, and after the run).
    pub(crate) fn due(&self, index: usize) -> Option<(u32, u32)> {
        match &self.plan {
            Some(plan) if !plan.free_run => self.cursor.get(index).copied().flatten(),
            _ => None,
        }
    }

    /// Whether `stamp` is the run's last cycle (the closing one of its last trial).
    pub(crate) fn is_last(&self, stamp: &Stamp) -> bool {
        self.plan
            .as_ref()
            .is_some_and(|p| stamp.closing && stamp.step == p.steps && stamp.trial + 1 == p.trials)
    }

    /// Whether the run has started.
    pub(crate) fn started(&self) -> bool {
        self.plan.is_some()
    }

    /// Whether input `index` takes a message stamped `stamp` (arriving on `key`) now; a message
    /// it does not take is counted as dropped.
    pub(crate) fn admit(&mut self, index: usize, stamp: &Stamp, key: &str) -> bool {
        match self.verdict(index, stamp) {
            Ok(()) => true,
            Err(why) => {
                self.dropped.count(format_args!("`{key}`: {why}"));
                false
            }
        }
    }

    fn verdict(&mut self, index: usize, stamp: &Stamp) -> Result<(), String> {
        if stamp.run_id.as_str() != self.run {
            return Err(format!("stamped for run `{}`", stamp.run_id));
        }
        let here = (stamp.trial, stamp.step);
        let Some(plan) = &self.plan else {
            return match self.hold {
                true => Ok(()),
                false => Err("before the start".into()),
            };
        };
        let cursor = self.cursor.get_mut(index).ok_or("no such input")?;
        let in_run = stamp.trial < plan.trials
            && stamp.step <= plan.steps
            && stamp.closing == (stamp.step == plan.steps);
        let due = match (plan.free_run, *cursor) {
            (true, last) => last.is_none_or(|last| here > last),
            (false, Some(next)) => here == next,
            (false, None) => false,
        };
        if !(in_run && due) {
            return Err(match *cursor {
                Some((t, s)) if !plan.free_run => format!(
                    "stamped trial {} step {}, not the cycle due (trial {t} step {s})",
                    stamp.trial, stamp.step
                ),
                _ => format!(
                    "stamped trial {} step {}, out of the run or of order",
                    stamp.trial, stamp.step
                ),
            });
        }
        *cursor = match plan.free_run {
            true => Some(here),
            false if stamp.step < plan.steps => Some((stamp.trial, stamp.step + 1)),
            false if stamp.trial + 1 < plan.trials => Some((stamp.trial + 1, 0)),
            false => None,
        };
        Ok(())
    }
}

/// `inner` behind `gate`: only the messages it admits on each input (arriving on `keys`) pass.
pub(crate) fn gated_sink(gate: &Arc<Mutex<Gate>>, keys: Vec<String>, inner: Sink) -> Sink {
    let gate = gate.clone();
    Arc::new(move |index, message| {
        let key = keys.get(index).map_or("?", String::as_str);
        let admitted = gate
            .lock()
            .is_ok_and(|mut gate| gate.admit(index, &message.stamp, key));
        if admitted {
            inner(index, message);
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use lida_core::RunId;

    fn stamp(run: &str, trial: u32, step: u32, steps: u32) -> Stamp {
        Stamp {
            run_id: RunId::new(run),
            trial,
            step,
            virtual_ns: 0,
            closing: step == steps,
        }
    }

    fn protocol(free_run: Option<f64>) -> Protocol {
        Protocol {
            run_id: RunId::new("r"),
            trials: 2,
            steps: 2,
            free_run,
            ..Protocol::default()
        }
    }

    #[test]
    fn lockstep_takes_each_cycle_once_in_order_and_counts_the_rest() {
        let dropped = Dropped::default();
        let mut gate = Gate::new("r", 1, true, dropped.clone());
        gate.start(&protocol(None));
        let mut taken = Vec::new();
        for (run, trial, step) in [
            ("r", 0, 0),
            ("r", 0, 0), // a replay
            ("x", 0, 1), // another run
            ("r", 0, 2), // ahead
            ("r", 0, 1),
            ("r", 0, 2),
            ("r", 5, 0), // beyond the run
            ("r", 1, 0),
            ("r", 1, 1),
            ("r", 1, 2),
            ("r", 1, 2), // after the end
        ] {
            if gate.admit(0, &stamp(run, trial, step, 2), "k") {
                taken.push((trial, step));
            }
        }
        assert_eq!(taken, [(0, 0), (0, 1), (0, 2), (1, 0), (1, 1), (1, 2)]);
        assert_eq!(gate.due(0), None, "after the run nothing is due");
        assert_eq!(dropped.total(), 5);
        let mut wrong_closing = stamp("r", 0, 0, 2);
        wrong_closing.closing = true;
        let mut fresh = Gate::new("r", 1, true, dropped.clone());
        fresh.start(&protocol(None));
        assert!(!fresh.admit(0, &wrong_closing, "k"));
    }

    #[test]
    fn free_run_takes_later_cycles_only_and_before_the_start_holds_or_drops() {
        let dropped = Dropped::default();
        let mut gate = Gate::new("r", 2, true, dropped.clone());
        assert!(
            gate.admit(1, &stamp("r", 9, 9, 2), "k"),
            "held until the start"
        );
        assert!(!gate.admit(1, &stamp("x", 0, 0, 2), "k"));
        gate.start(&protocol(Some(1.0)));
        assert!(gate.admit(0, &stamp("r", 0, 1, 2), "k"));
        assert!(!gate.admit(0, &stamp("r", 0, 1, 2), "k"));
        assert!(!gate.admit(0, &stamp("r", 0, 0, 2), "k"));
        assert!(gate.admit(0, &stamp("r", 1, 0, 2), "k"));
        assert!(gate.admit(1, &stamp("r", 0, 0, 2), "k"), "inputs are apart");
        assert!(!gate.admit(0, &stamp("r", 2, 0, 2), "k"));
        assert_eq!(dropped.total(), 4);
        let mut closed = Gate::new("r", 1, false, dropped.clone());
        assert!(!closed.admit(0, &stamp("r", 0, 0, 2), "k"));
        assert_eq!(dropped.total(), 5);
    }
}
