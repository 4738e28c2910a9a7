//! The reward-update trace: one JSON object per line per Q update, in the order the SMS made
//! them (fields: trial, step, fsm, state, command, reward, next_state, q_before, max_next_q,
//! delta, beta, n, s, q_after, policy, visits). `n` and `s` are the memory the policy computed
//! β from (integers, or fractional under a decaying memory); `policy` is the policy in force and
//! `visits` the entry's earlier updates.
//!
//! In a world with `[[regime]]`s each line also says which `regime` was in force at the step
//! of the rewarded command (`base`, a regime's name, or several joined by `+`): the world's
//! own regime process rerun for the run's seed (`lida_environment::RegimeTrace`), so it is
//! the same in process and launched. In a world with `[[event]]`s, the first update at or
//! after an event's (trial, step) says so in an `event` field (`trial 2 step 0: box.*.mass =
//! 4`; several events that took effect since the update before are joined by `; `). A world
//! without regimes and events writes the lines as before, byte for byte.
//!
//! A live parameter change (`lida param set`) is said the same way, in the `event` field of
//! the first update at or after the cycle it took effect at (`trial 1 step 40:
//! attention.base_activation = 0.2 (live)`).
//!
//! With a graph of several attention codelets competing, each line also names the `codelet`
//! whose coalition won the broadcast that cued the update; the paper's one-codelet graph
//! writes the lines as before.

use anyhow::{Context, Result};
use lida_core::config::WorldConfig;
use lida_core::{RewardEvent, RewardUpdate, Stamp};
use lida_environment::RegimeTrace;
use lida_runtime::Observer;
use serde::Serialize;
use std::fs::File;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

/// Writes the trace of a run to a file.
pub struct TraceWriter {
    path: PathBuf,
    out: BufWriter<File>,
    error: Option<std::io::Error>,
    /// The regime of each step, in a world with regimes.
    regimes: Option<RegimeTrace>,
    /// The world's events in the order they apply: their (trial, step) and their words.
    events: Vec<((u32, u32), String)>,
    /// The first event not yet in the trace.
    next_event: usize,
    /// Reopened for a resumed run: the events before its first update are in the part kept.
    resumed: bool,
    /// Whether lines name the winning codelet (a graph of several).
    codelets: bool,
}

/// A trace line with what the run adds to the update: the regime of its step (a world with
/// regimes), the codelet whose broadcast cued it (a graph of several codelets), the events
/// that took effect since the update before.
#[derive(Serialize)]
struct Line<'a> {
    #[serde(flatten)]
    update: &'a RewardUpdate,
    #[serde(skip_serializing_if = "Option::is_none")]
    regime: Option<&'a str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    codelet: Option<&'a str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    event: Option<String>,
}

/// A world's events in the order they apply.
fn events_of(world: &WorldConfig) -> Vec<((u32, u32), String)> {
    let mut events: Vec<((u32, u32), String)> = world
        .events
        .iter()
        .map(|e| (e.at.key(), e.describe()))
        .collect();
    // Stable: events at one point stay in the file's order.
    events.sort_by_key(|(at, _)| *at);
    events
}

impl TraceWriter {
    /// Creates (truncates) the trace file of a run of `world` seeded `seed`.
    pub fn create(path: &Path, world: &WorldConfig, seed: u64) -> Result<Self> {
        let regimes = RegimeTrace::new(world, seed).context("the world's regimes")?;
        let file = File::create(path)
            .with_context(|| format!("cannot create trace file {}", path.display()))?;
        Ok(Self {
            path: path.to_path_buf(),
            out: BufWriter::new(file),
            error: None,
            regimes,
            events: events_of(world),
            next_event: 0,
            resumed: false,
            codelets: false,
        })
    }

    /// Reopens the trace of a run resumed where the trace was `len` bytes long: what the run
    /// wrote after that (the rewound part) is cut off, and new lines follow.
    pub fn resume(path: &Path, world: &WorldConfig, seed: u64, len: u64) -> Result<Self> {
        let regimes = RegimeTrace::new(world, seed).context("the world's regimes")?;
        let context = || format!("cannot reopen trace file {}", path.display());
        let mut file = std::fs::OpenOptions::new()
            .write(true)
            .create(true)
            .truncate(false)
            .open(path)
            .with_context(context)?;
        let found = file.metadata().with_context(context)?.len();
        if found < len {
            anyhow::bail!(
                "trace file {} is {found} bytes, shorter than the {len} its checkpoint says: \
                 not this run's trace",
                path.display()
            );
        }
        file.set_len(len).with_context(context)?;
        file.seek(SeekFrom::End(0)).with_context(context)?;
        Ok(Self {
            path: path.to_path_buf(),
            out: BufWriter::new(file),
            error: None,
            regimes,
            events: events_of(world),
            next_event: 0,
            resumed: true,
            codelets: false,
        })
    }

    /// Names the winning codelet on every line (a graph of several codelets).
    pub fn with_codelets(mut self, codelets: bool) -> Self {
        self.codelets = codelets;
        self
    }

    /// Flushes what was written and says how long the file is now (for a checkpoint).
    pub fn len(&mut self) -> Result<u64> {
        if let Some(e) = self.error.take() {
            return Err(e).with_context(|| format!("writing trace file {}", self.path.display()));
        }
        let context = || format!("writing trace file {}", self.path.display());
        self.out.flush().with_context(context)?;
        self.out.get_mut().stream_position().with_context(context)
    }

    /// Cuts the file back to `len` bytes (a rewound trial's lines go) and writes on from there.
    #[cfg(feature = "bus")]
    pub fn truncate(&mut self, len: u64) -> Result<()> {
        let context = || format!("cutting trace file {}", self.path.display());
        self.out.flush().with_context(context)?;
        let file = self.out.get_mut();
        file.set_len(len).with_context(context)?;
        file.seek(SeekFrom::Start(len)).with_context(context)?;
        Ok(())
    }

    /// Flushes the file; reports the first write error, if any.
    pub fn finish(mut self) -> Result<()> {
        if let Some(e) = self.error.take() {
            return Err(e).with_context(|| format!("writing trace file {}", self.path.display()));
        }
        self.out
            .flush()
            .with_context(|| format!("writing trace file {}", self.path.display()))
    }
}

impl TraceWriter {
    /// A live parameter change (`lida param set`): said, as an event is, on the first update
    /// at or after the cycle it took effect at that is not written yet.
    #[cfg(feature = "bus")]
    pub fn on_param_change(&mut self, change: &lida_runtime::ParamChange) {
        let at = (change.trial, change.step);
        let words = format!(
            "trial {} step {}: {} (live)",
            change.trial,
            change.step,
            change.describe()
        );
        let position = self.events.partition_point(|(a, _)| *a <= at);
        self.events
            .insert(position.max(self.next_event), (at, words));
    }

    /// The events that took effect at or before (`trial`, `step`) and are not in the trace
    /// yet, joined by `; `.
    fn events_since(&mut self, trial: u32, step: u32) -> Option<String> {
        if std::mem::take(&mut self.resumed) {
            let before = self.events.iter().take_while(|(at, _)| *at < (trial, 0));
            self.next_event = before.count();
        }
        let due = self.events[self.next_event..]
            .iter()
            .take_while(|(at, _)| *at <= (trial, step));
        let words: Vec<&str> = due.map(|(_, words)| words.as_str()).collect();
        self.next_event += words.len();
        (!words.is_empty()).then(|| words.join("; "))
    }
}

impl Observer for TraceWriter {
    fn on_reward(&mut self, _: &Stamp, event: &RewardEvent) {
        let Some(update) = &event.update else { return };
        if self.error.is_some() {
            return;
        }
        let codelet = event.codelet.as_deref().filter(|_| self.codelets);
        let json = if self.regimes.is_none() && self.events.is_empty() && codelet.is_none() {
            serde_json::to_writer(&mut self.out, update)
        } else {
            let words = self.events_since(update.trial, update.step);
            let regime = self
                .regimes
                .as_mut()
                .map(|r| r.label(update.trial, update.step));
            let line = Line {
                update,
                regime,
                codelet,
                event: words,
            };
            serde_json::to_writer(&mut self.out, &line)
        };
        let written = json
            .map_err(std::io::Error::other)
            .and_then(|()| self.out.write_all(b"\n"));
        if let Err(e) = written {
            self.error = Some(e);
        }
    }
}
