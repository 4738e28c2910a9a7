//! The commands the SMS issued and has not yet been rewarded for, matched to broadcasts by
//! stamp.
//!
//! A broadcast stamped (trial t, step j) holds the percepts sensed at step j, after the
//! command of step j − 1 moved the robot: it rewards that command and no other. In lockstep
//! every broadcast carries its cycle's stamp, so it rewards the command of the cycle before,
//! as it always did. Free-running, the SMS cycles when the dorsal stream (one hop from
//! Sensory Memory) brings step k, while the broadcast of step k is still on its way through
//! PAM, the CSM, attention and the Global Workspace: the newest broadcast it has is of step
//! k − 1, and it must reward the command of step k − 2, not the one of step k − 1 (whose
//! consequences it cannot show: it was sensed before that command was applied).
//!
//! Commands older than a broadcast's match can no longer be rewarded (their broadcast was
//! missed or superseded): they are dropped and counted. A cycle without a broadcast keeps
//! every pending command, since a broadcast of a later step may still reward it.

use lida_core::Stamp;
use std::collections::VecDeque;

/// At most this many commands wait for their broadcasts; an older one is dropped (counted).
/// Lockstep holds at most two; a free-running SMS whose broadcasts lag further than this
/// many steps learns from none of them.
pub(crate) const MAX_PENDING: usize = 32;

/// A command waiting for the broadcast that shows its consequences.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Pending {
    /// The cycle that issued it.
    pub stamp: Stamp,
    /// The FSM that issued it.
    pub fsm: usize,
    /// That FSM's state when it chose.
    pub state: usize,
    /// The command, by the FSM's own index.
    pub local_command: usize,
}

/// The pending commands, oldest first, of one trial.
#[derive(Clone, Debug, Default)]
pub(crate) struct PendingCommands {
    queue: VecDeque<Pending>,
}

impl PendingCommands {
    /// Adds the command of a cycle; returns how many were dropped to keep [`MAX_PENDING`].
    pub fn push(&mut self, pending: Pending) -> u64 {
        self.queue.push_back(pending);
        let over = self.queue.len().saturating_sub(MAX_PENDING);
        self.queue.drain(..over);
        over as u64
    }

    /// The command a broadcast stamped `broadcast` rewards (the one of the step before it, in
    /// its trial), if it is pending, and how many older ones it leaves unrewardable (dropped).
    pub fn take_for(&mut self, broadcast: &Stamp) -> (Option<Pending>, u64) {
        let (trial, step) = (broadcast.trial, broadcast.step);
        // Step 0's broadcast rewards nothing, and leaves nothing of an earlier trial.
        let rewarded = (trial, step.saturating_sub(1));
        let mut dropped = 0;
        while let Some(front) = self.queue.front() {
            let at = (front.stamp.trial, front.stamp.step);
            if step > 0 && at == rewarded {
                return (self.queue.pop_front(), dropped);
            }
            if at >= rewarded {
                break;
            }
            self.queue.pop_front();
            dropped += 1;
        }
        (None, dropped)
    }

    /// Drops every pending command (the trial ended); returns how many.
    pub fn clear(&mut self) -> u64 {
        let n = self.queue.len() as u64;
        self.queue.clear();
        n
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(trial: u32, step: u32) -> Stamp {
        Stamp {
            trial,
            step,
            ..Stamp::default()
        }
    }

    fn pending(trial: u32, step: u32) -> Pending {
        Pending {
            stamp: at(trial, step),
            fsm: 0,
            state: step as usize,
            local_command: 0,
        }
    }

    /// Pending steps, then a broadcast's (trial, step): the step rewarded, the ones dropped,
    /// and the steps still pending.
    #[test]
    fn a_broadcast_rewards_the_command_of_the_step_before_its_own() {
        type Case = (
            &'static str,
            &'static [u32],
            (u32, u32),
            Option<u32>,
            u64,
            &'static [u32],
        );
        let cases: &[Case] = &[
            (
                "lockstep: step k rewards k-1",
                &[4],
                (0, 5),
                Some(4),
                0,
                &[],
            ),
            (
                "free-run: broadcast k-1 at cycle k",
                &[3, 4],
                (0, 4),
                Some(3),
                0,
                &[4],
            ),
            (
                "a broadcast missed: older ones dropped",
                &[1, 2, 3, 4],
                (0, 4),
                Some(3),
                2,
                &[4],
            ),
            (
                "the broadcast of a command not issued",
                &[2, 4],
                (0, 4),
                None,
                1,
                &[4],
            ),
            (
                "a broadcast older than every command",
                &[4, 5],
                (0, 3),
                None,
                0,
                &[4, 5],
            ),
            (
                "step 0's broadcast rewards nothing",
                &[0],
                (0, 0),
                None,
                0,
                &[0],
            ),
            ("nothing pending", &[], (0, 7), None, 0, &[]),
            (
                "a later trial's broadcast drops all",
                &[8, 9],
                (1, 0),
                None,
                2,
                &[],
            ),
        ];
        for (name, steps, (trial, step), rewarded, dropped, left) in cases {
            let mut p = PendingCommands::default();
            for &s in *steps {
                assert_eq!(p.push(pending(0, s)), 0);
            }
            let (got, n) = p.take_for(&at(*trial, *step));
            assert_eq!(got.map(|g| g.stamp.step), *rewarded, "{name}");
            assert_eq!(n, *dropped, "{name}");
            let rest: Vec<u32> = p.queue.iter().map(|q| q.stamp.step).collect();
            assert_eq!(rest, *left, "{name}");
        }
    }

    #[test]
    fn the_queue_keeps_the_newest_commands_and_counts_the_rest() {
        let mut p = PendingCommands::default();
        let dropped: u64 = (0..MAX_PENDING as u32 + 3)
            .map(|s| p.push(pending(0, s)))
            .sum();
        assert_eq!(dropped, 3);
        assert_eq!(p.queue.front().map(|q| q.stamp.step), Some(3));
        assert_eq!(p.clear(), MAX_PENDING as u64);
        assert_eq!(p.clear(), 0);
    }
}
