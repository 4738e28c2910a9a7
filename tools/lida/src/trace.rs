//! The reward-update trace: one JSON object per line per Q update, in the order the SMS made
//! them (fields: trial, step, fsm, state, command, reward, next_state, q_before, max_next_q,
//! delta, beta, n, s, q_after, policy, visits). `n` and `s` are the memory the policy computed
//! β from (integers, or fractional under a decaying memory); `policy` is the policy in force and
//! `visits` the entry's earlier updates.

use anyhow::{Context, Result};
use lida_core::RewardEvent;
use lida_runtime::Observer;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Writes the trace of a run to a file.
pub struct TraceWriter {
    path: PathBuf,
    out: BufWriter<File>,
    error: Option<std::io::Error>,
}

impl TraceWriter {
    /// Creates (truncates) the trace file.
    pub fn create(path: &Path) -> Result<Self> {
        let file = File::create(path)
            .with_context(|| format!("cannot create trace file {}", path.display()))?;
        Ok(Self {
            path: path.to_path_buf(),
            out: BufWriter::new(file),
            error: None,
        })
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

impl Observer for TraceWriter {
    fn on_reward(&mut self, event: &RewardEvent) {
        let Some(update) = &event.update else { return };
        if self.error.is_some() {
            return;
        }
        let written = serde_json::to_writer(&mut self.out, update)
            .map_err(std::io::Error::other)
            .and_then(|()| self.out.write_all(b"\n"));
        if let Err(e) = written {
            self.error = Some(e);
        }
    }
}
