//! Recording off the cycle's thread: an [`Observer`] that hands each cycle's messages, in
//! batches, to a writer thread owning a [`Recorder`]. The cycle thread only moves a shared
//! pointer into a buffer; JSON encoding, MCAP framing, zstd compression and the Foxglove scene
//! happen on the other core. The channel is bounded, so a writer that falls behind makes the
//! run wait: nothing is dropped.

use crate::recorder::{RecordError, Recorder, RunInfo};
use lida_core::{Stamped, SubstepFrame};
use lida_runtime::{CycleMessages, Observer, TrialReport};
use std::path::Path;
use std::sync::Arc;
use std::sync::mpsc;
use std::thread::JoinHandle;

/// Cycles moved to the writer at once: the writer thread then wakes every few cycles, not
/// for every one.
const BATCH: usize = 64;
/// Batches in flight at most (~4k cycles) before the run waits for the writer.
const BATCHES_IN_FLIGHT: usize = 64;

/// One entry of a batch.
enum Item {
    /// Every message of a cycle (as [`Observer::on_messages`]).
    Cycle(Arc<CycleMessages>),
    /// The substep frames of a step (as [`Observer::on_substeps`]).
    Substeps(Vec<Stamped<SubstepFrame>>),
    /// A trial ended (as [`Observer::on_trial_end`]).
    TrialEnd(Box<TrialReport>),
}

/// Cycles on their way to the writer. The writer sends batches back, for the cycle thread to
/// free their messages and reuse them.
type Batch = Vec<Item>;

/// A [`Recorder`] on its own thread.
pub struct BackgroundRecorder {
    batch: Batch,
    sender: Option<mpsc::SyncSender<Batch>>,
    spare: mpsc::Receiver<Batch>,
    writer: Option<JoinHandle<Result<u64, RecordError>>>,
}

impl BackgroundRecorder {
    /// Creates the file (errors here are the file's: they come back at once) and starts the
    /// writer thread.
    pub fn create(path: &Path, info: &RunInfo) -> Result<Self, RecordError> {
        let mut recorder = Recorder::create(path, info)?;
        let (sender, receiver) = mpsc::sync_channel::<Batch>(BATCHES_IN_FLIGHT);
        let (give_back, spare) = mpsc::channel::<Batch>();
        let writer = std::thread::Builder::new()
            .name("mcap-writer".into())
            .spawn(move || {
                for batch in receiver {
                    for item in &batch {
                        match item {
                            Item::Cycle(messages) => recorder.on_messages(messages),
                            Item::Substeps(frames) => recorder.on_substeps(frames),
                            Item::TrialEnd(report) => recorder.on_trial_end(report),
                        }
                    }
                    // Back whole: the cycle thread, which allocated the messages, frees them
                    // (frees across threads contend on the allocator's arena lock).
                    let _ = give_back.send(batch);
                }
                recorder.finish()
            })
            .map_err(|source| RecordError::Create {
                path: path.to_owned(),
                source,
            })?;
        Ok(Self {
            batch: Batch::with_capacity(BATCH),
            sender: Some(sender),
            spare,
            writer: Some(writer),
        })
    }

    fn flush(&mut self) {
        if self.batch.is_empty() {
            return;
        }
        let next = match self.spare.try_recv() {
            Ok(mut used) => {
                used.clear();
                used
            }
            Err(_) => Batch::with_capacity(BATCH),
        };
        let batch = std::mem::replace(&mut self.batch, next);
        // A send fails only if the writer thread ended; `finish` then reports why.
        if let Some(sender) = &self.sender {
            let _ = sender.send(batch);
        }
    }

    /// Writes what is buffered, waits for the writer, closes the file with its summary and
    /// returns the message count (or the first error the writer met).
    pub fn finish(mut self) -> Result<u64, RecordError> {
        self.close()
    }

    fn close(&mut self) -> Result<u64, RecordError> {
        self.flush();
        self.sender = None;
        match self.writer.take().map(JoinHandle::join) {
            Some(Ok(result)) => result,
            Some(Err(_)) => Err(RecordError::Mcap {
                path: Default::default(),
                reason: "the MCAP writer thread panicked".into(),
            }),
            None => Ok(0),
        }
    }
}

impl Drop for BackgroundRecorder {
    /// A recorder dropped without `finish` (an error elsewhere ended the run) still closes
    /// its file with a summary: what was recorded stays readable.
    fn drop(&mut self) {
        if self.writer.is_some()
            && let Err(e) = self.close()
        {
            tracing::error!("{e}");
        }
    }
}

impl Observer for BackgroundRecorder {
    fn wants_messages(&self) -> bool {
        true
    }

    fn on_messages(&mut self, messages: &Arc<CycleMessages>) {
        self.batch.push(Item::Cycle(messages.clone()));
        if self.batch.len() >= BATCH {
            self.flush();
        }
    }

    fn on_substeps(&mut self, frames: &[Stamped<SubstepFrame>]) {
        self.batch.push(Item::Substeps(frames.to_vec()));
    }

    fn on_trial_end(&mut self, trial: &TrialReport) {
        self.batch.push(Item::TrialEnd(Box::new(trial.clone())));
        self.flush();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_the_same_file_as_the_recorder_on_the_cycle_thread() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let (agent, world) = lida_config::load_pair(
            root.join("agent_configs/dynamic.toml"),
            root.join("world_configs/paper_arena.toml"),
        )
        .unwrap();
        let protocol = lida_runtime::Protocol {
            trials: 2,
            steps: 60,
            ..lida_runtime::Protocol::default()
        };
        let info = RunInfo {
            run_id: protocol.run_id.to_string(),
            world_config: toml::to_string(&world.config).unwrap(),
            ..RunInfo::default()
        };
        let dir = tempfile::tempdir().unwrap();
        let (inline, background) = (dir.path().join("a.mcap"), dir.path().join("b.mcap"));
        let mut recorder = Recorder::create(&inline, &info).unwrap();
        lida_runtime::run_in_process(&agent.config, &world.config, &protocol, &mut recorder)
            .unwrap();
        let n = recorder.finish().unwrap();
        let mut recorder = BackgroundRecorder::create(&background, &info).unwrap();
        let report =
            lida_runtime::run_in_process(&agent.config, &world.config, &protocol, &mut recorder)
                .unwrap();
        assert_eq!(recorder.finish().unwrap(), n);
        let counts: std::collections::BTreeMap<String, u64> = crate::inspect(&inline)
            .unwrap()
            .channels
            .into_iter()
            .map(|c| (c.topic, c.messages))
            .collect();
        let drawn = |prefix: &str| -> u64 {
            counts
                .iter()
                .filter(|(t, _)| t.starts_with(prefix))
                .map(|(_, n)| n)
                .sum()
        };
        // Foxglove's: a scene and a transform a cycle, a reward event per update, the two
        // trial ends, and the policy of each FSM that learned, once.
        assert_eq!(counts["/lida/scene"], 2 * 61);
        assert_eq!(counts["/lida/tf"], 2 * 61);
        assert_eq!(counts["/lida/trial"], 2);
        assert_eq!(drawn("/lida/fsm/"), report.reward_updates);
        let policies = drawn("/lida/policy");
        assert!((1..=4).contains(&policies), "{policies}");
        // The run's own: 9 messages a cycle, 5 substep frames a step applied, the trial ends.
        assert_eq!(
            n,
            2 * 61 * 9 + 2 * 60 * 5 + 2 + 2 * 61 * 2 + 2 + report.reward_updates + policies
        );
        assert!(std::fs::read(&inline).unwrap() == std::fs::read(&background).unwrap());
    }

    #[test]
    fn a_dropped_recorder_still_finishes_its_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("dropped.mcap");
        let recorder = BackgroundRecorder::create(&path, &RunInfo::default()).unwrap();
        drop(recorder);
        assert!(crate::inspect(&path).unwrap().has_summary);
    }
}
