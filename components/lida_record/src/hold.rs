//! Holding back the newest trials of a recording whose run may rewind (`lida launch --restart
//! --record`). A restarted run goes on from the start of the trial its newest complete
//! checkpoint is of: the one the death interrupted, or the one before it. So the recorder
//! keeps the messages of the two newest trials in memory and writes a message only once a
//! rewind can no longer reach it; a `control/rewind` mark drops the held messages of the
//! trials rewound, and the recording then holds each cycle once, as an undisturbed run's does.
//!
//! A message belongs to the trial its own virtual time falls in (the newest trial whose first
//! frame came no later), messages without a stamp to the newest trial so far: the dead run's
//! stats and checkpoints go with the part rewound. The cost is memory: two trials of messages
//! (~10 MB for the paper's 500 steps), written at the latest when the recording finishes.

use std::collections::{BTreeMap, VecDeque};

/// The part of a `control/rewind` mark the recording needs: the trial the run goes on from.
#[derive(serde::Deserialize)]
pub(crate) struct RewindMark {
    /// That trial.
    pub trial: u32,
}

/// A message held back.
pub(crate) struct Held {
    /// Its channel.
    pub channel: u16,
    /// Its sequence on the channel.
    pub sequence: u32,
    /// Its log time.
    pub log_time: u64,
    /// The virtual time it belongs to (its stamp's, or the newest time seen).
    pub virtual_ns: u64,
    /// Its bytes.
    pub bytes: Vec<u8>,
}

/// What a rewind dropped.
#[derive(Debug, Default, PartialEq)]
pub(crate) struct Dropped {
    /// Messages dropped.
    pub messages: usize,
    /// Per channel, the first sequence dropped (the next message takes it again).
    pub sequences: BTreeMap<u16, u32>,
    /// The rewound part reached messages already written (the rewind went further back than
    /// the trials held): the recording keeps them.
    pub already_written: bool,
}

/// The messages of the two newest trials of a recording, held back.
#[derive(Default)]
pub(crate) struct TrialHold {
    held: VecDeque<Held>,
    /// The virtual time of each trial's first frame.
    trial_starts: BTreeMap<u32, u64>,
    /// The newest virtual time of a message written.
    written_until: Option<u64>,
}

impl TrialHold {
    /// Holds `message` back.
    pub(crate) fn push(&mut self, message: Held) {
        self.held.push_back(message);
    }

    /// A frame of `trial` at `virtual_ns` was recorded.
    pub(crate) fn saw_frame(&mut self, trial: u32, virtual_ns: u64) {
        let start = self.trial_starts.entry(trial).or_insert(virtual_ns);
        *start = (*start).min(virtual_ns);
    }

    /// The messages no rewind can reach any more, in the order they came: those before the
    /// second newest trial seen.
    pub(crate) fn ready(&mut self) -> Vec<Held> {
        let Some(&boundary) = self.trial_starts.values().rev().nth(1) else {
            return Vec::new();
        };
        let mut ready = Vec::new();
        while self.held.front().is_some_and(|h| h.virtual_ns < boundary) {
            ready.extend(self.held.pop_front());
        }
        self.note_written(&ready);
        ready
    }

    /// Everything held, for the end of the recording.
    pub(crate) fn drain(&mut self) -> Vec<Held> {
        let all: Vec<Held> = self.held.drain(..).collect();
        self.note_written(&all);
        all
    }

    fn note_written(&mut self, written: &[Held]) {
        if let Some(newest) = written.iter().map(|h| h.virtual_ns).max() {
            self.written_until = Some(self.written_until.map_or(newest, |t| t.max(newest)));
        }
    }

    /// The run rewinds to the start of `trial`: drops the messages held of it and the trials
    /// after it.
    pub(crate) fn rewind(&mut self, trial: u32) -> Dropped {
        let Some(&cut) = self.trial_starts.get(&trial) else {
            // No frame of that trial was recorded: nothing of it is here to drop.
            return Dropped::default();
        };
        let mut dropped = Dropped {
            already_written: self.written_until.is_some_and(|t| t >= cut),
            ..Dropped::default()
        };
        self.held.retain(|h| {
            let keep = h.virtual_ns < cut;
            if !keep {
                dropped.messages += 1;
                let first = dropped.sequences.entry(h.channel).or_insert(h.sequence);
                *first = (*first).min(h.sequence);
            }
            keep
        });
        self.trial_starts.retain(|t, _| *t < trial);
        dropped
    }

    /// The newest log time of a message still held, if any.
    pub(crate) fn last_log_time(&self) -> Option<u64> {
        self.held.iter().map(|h| h.log_time).max()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn message(channel: u16, sequence: u32, virtual_ns: u64) -> Held {
        Held {
            channel,
            sequence,
            log_time: virtual_ns,
            virtual_ns,
            bytes: vec![],
        }
    }

    /// Trials of 10 ns, one message per ns on channel 1.
    fn run_to(hold: &mut TrialHold, until: u64) -> Vec<u64> {
        let mut written = Vec::new();
        for t in 0..until {
            if t % 10 == 0 {
                hold.saw_frame((t / 10) as u32, t);
            }
            hold.push(message(1, t as u32 + 1, t));
            written.extend(hold.ready().iter().map(|h| h.virtual_ns));
        }
        written
    }

    #[test]
    fn the_two_newest_trials_are_held_and_older_ones_written() {
        let mut hold = TrialHold::default();
        let written = run_to(&mut hold, 35);
        // Trials 2 and 3 are held; 0 and 1 written, in order.
        assert_eq!(written, (0..20).collect::<Vec<_>>());
        assert_eq!(hold.held.len(), 15);
    }

    #[test]
    fn a_rewind_drops_the_trials_from_its_own_on_and_nothing_before() {
        let mut hold = TrialHold::default();
        run_to(&mut hold, 35);
        // A late message of trial 2 (its stamp) comes after trial 3 began.
        hold.push(message(2, 1, 29));
        let dropped = hold.rewind(3);
        assert_eq!(dropped.messages, 5);
        assert_eq!(dropped.sequences, BTreeMap::from([(1, 31)]));
        assert!(!dropped.already_written);
        let left: Vec<u64> = hold.drain().iter().map(|h| h.virtual_ns).collect();
        assert_eq!(left, (20..30).chain([29]).collect::<Vec<_>>());
    }

    #[test]
    fn a_rewind_further_back_than_held_says_so() {
        let mut hold = TrialHold::default();
        run_to(&mut hold, 35);
        let dropped = hold.rewind(1);
        assert!(dropped.already_written);
        assert_eq!(dropped.messages, 15);
        // A rewind to a trial never recorded drops nothing.
        assert_eq!(hold.rewind(7), Dropped::default());
    }
}
