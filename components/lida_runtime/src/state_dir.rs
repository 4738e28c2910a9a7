//! The state directory of a run (`--state-dir`): its newest complete checkpoint as
//! `checkpoint.json`, written atomically (a temporary file in the same directory, synced, then
//! a rename), so a run killed at any moment leaves the previous checkpoint or the new one,
//! never half of one. A [`CheckpointWriter`] does the writing on a thread of its own: a sync
//! waits for the disk (10–20 ms here), which the run's cycles must not, and costs the busy
//! cores the kernel's journal work, so it syncs at most every [`SYNC_PERIOD`] and at the end.

use crate::checkpoint::{CheckpointError, PendingCheckpoint, RunCheckpoint};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::thread::JoinHandle;
use std::time::Instant;

/// The directory a run keeps its newest checkpoint in.
#[derive(Clone, Debug)]
pub struct StateDir {
    path: PathBuf,
}

/// The checkpoint's file name in a state directory.
pub const CHECKPOINT_FILE: &str = "checkpoint.json";

impl StateDir {
    /// The state directory at `path`, created if missing.
    pub fn create(path: &Path) -> Result<Self, CheckpointError> {
        std::fs::create_dir_all(path).map_err(|source| CheckpointError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Ok(Self {
            path: path.to_path_buf(),
        })
    }

    /// The directory.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Writes `name` atomically: a temporary file beside it, synced, then renamed over it.
    pub fn write_atomic(&self, name: &str, bytes: &[u8]) -> Result<(), CheckpointError> {
        self.write_replacing(name, bytes, true)
    }

    /// Writes `name` atomically (a temporary file beside it, renamed over it), synced to the
    /// disk first if `sync`. Unsynced, a killed process still leaves the old file or the new
    /// one (the rename is atomic and the kernel keeps what was written); only a crash of the
    /// machine may lose the newest writes.
    fn write_replacing(&self, name: &str, bytes: &[u8], sync: bool) -> Result<(), CheckpointError> {
        let target = self.path.join(name);
        let temp = self.path.join(format!(".{name}.tmp"));
        let io = |source| CheckpointError::Io {
            path: target.clone(),
            source,
        };
        let mut file = std::fs::File::create(&temp).map_err(io)?;
        file.write_all(bytes).map_err(io)?;
        if sync {
            file.sync_all().map_err(io)?;
        }
        std::fs::rename(&temp, &target).map_err(io)
    }

    /// Syncs `name` to the disk.
    fn sync(&self, name: &str) -> Result<(), CheckpointError> {
        let path = self.path.join(name);
        std::fs::File::open(&path)
            .and_then(|f| f.sync_all())
            .map_err(|source| CheckpointError::Io { path, source })
    }

    /// Replaces the checkpoint with `checkpoint`, synced to the disk.
    pub fn save(&self, checkpoint: &RunCheckpoint) -> Result<(), CheckpointError> {
        self.save_synced(checkpoint, true)
    }

    fn save_synced(&self, checkpoint: &RunCheckpoint, sync: bool) -> Result<(), CheckpointError> {
        let bytes = serde_json::to_vec(checkpoint).map_err(|source| CheckpointError::Json {
            component: "run".into(),
            source,
        })?;
        self.write_replacing(CHECKPOINT_FILE, &bytes, sync)
    }

    /// The newest checkpoint, if one was saved.
    pub fn load(&self) -> Result<Option<RunCheckpoint>, CheckpointError> {
        let path = self.path.join(CHECKPOINT_FILE);
        let bytes = match std::fs::read(&path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(source) => return Err(CheckpointError::Io { path, source }),
        };
        serde_json::from_slice(&bytes)
            .map(Some)
            .map_err(|source| CheckpointError::Json {
                component: format!("run ({})", path.display()),
                source,
            })
    }
}

/// How often a [`CheckpointWriter`] syncs a checkpoint to the disk at most. A sync of each
/// checkpoint (one a trial) cost a launched lockstep run +11% of its cycle on this machine's
/// disk (+1% on tmpfs): the kernel's journal work takes CPU time from the nodes' pollers. Every
/// checkpoint is still renamed into place atomically, so a killed run loses none; a crash of
/// the machine loses at most this much of them.
pub const SYNC_PERIOD: std::time::Duration = std::time::Duration::from_secs(10);

/// A checkpoint for a [`CheckpointWriter`]: built, or still to be built (on its thread).
pub enum ToWrite {
    /// A checkpoint.
    Built(RunCheckpoint),
    /// An in-process run's checkpoint, its module states still the modules' own types.
    Pending(PendingCheckpoint),
}

impl From<RunCheckpoint> for ToWrite {
    fn from(checkpoint: RunCheckpoint) -> Self {
        Self::Built(checkpoint)
    }
}

impl From<PendingCheckpoint> for ToWrite {
    fn from(checkpoint: PendingCheckpoint) -> Self {
        Self::Pending(checkpoint)
    }
}

/// Writes the checkpoints it is sent to a [`StateDir`] on a thread of its own (building
/// those still pending there): only the newest of those waiting, so a slow disk skips
/// checkpoints and never holds up the run. [`CheckpointWriter::finish`] waits for the last
/// one.
pub struct CheckpointWriter {
    tx: Option<mpsc::Sender<ToWrite>>,
    thread: Option<JoinHandle<Option<CheckpointError>>>,
}

impl CheckpointWriter {
    /// A writer into `dir`.
    pub fn spawn(dir: StateDir) -> Self {
        let (tx, rx) = mpsc::channel::<ToWrite>();
        let thread = std::thread::spawn(move || {
            let mut first_error = None;
            let (mut synced, mut unsynced) = (None::<Instant>, false);
            while let Ok(mut checkpoint) = rx.recv() {
                while let Ok(newer) = rx.try_recv() {
                    checkpoint = newer;
                }
                // Synced at most once a period (and the last one below).
                let sync = synced.is_none_or(|t| t.elapsed() >= SYNC_PERIOD);
                let saved = match checkpoint {
                    ToWrite::Built(c) => dir.save_synced(&c, sync),
                    ToWrite::Pending(c) => c.build().and_then(|c| dir.save_synced(&c, sync)),
                };
                match saved {
                    Ok(()) if sync => (synced, unsynced) = (Some(Instant::now()), false),
                    Ok(()) => unsynced = true,
                    Err(e) => {
                        tracing::error!("{e}: the previous checkpoint stays");
                        first_error.get_or_insert(e);
                    }
                }
            }
            if unsynced && let Err(e) = dir.sync(CHECKPOINT_FILE) {
                first_error.get_or_insert(e);
            }
            first_error
        });
        Self {
            tx: Some(tx),
            thread: Some(thread),
        }
    }

    /// Has `checkpoint` written (unless a newer one comes first).
    pub fn send(&self, checkpoint: impl Into<ToWrite>) {
        if let Some(tx) = &self.tx {
            let _ = tx.send(checkpoint.into());
        }
    }

    /// Waits until the newest checkpoint sent is written; the first write that failed, if
    /// one did (the checkpoint before it stayed in the directory).
    pub fn finish(mut self) -> Result<(), CheckpointError> {
        self.join().map_or(Ok(()), Err)
    }

    fn join(&mut self) -> Option<CheckpointError> {
        self.tx = None;
        let thread = self.thread.take()?;
        thread.join().unwrap_or_else(|_| {
            Some(CheckpointError::Io {
                path: PathBuf::new(),
                source: std::io::Error::other("the checkpoint writer panicked"),
            })
        })
    }
}

impl Drop for CheckpointWriter {
    fn drop(&mut self) {
        self.join();
    }
}
