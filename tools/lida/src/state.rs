//! A run's state directory as the `lida` command keeps it: the run's own arguments
//! (`run.json`, so `--resume DIR` needs nothing else) beside `lida_runtime`'s newest
//! checkpoint (`checkpoint.json`), both written atomically.

use crate::run::RunArgs;
use anyhow::{Context, Result, bail};
use lida_runtime::{RunCheckpoint, StateDir};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The manifest's file name.
pub const MANIFEST: &str = "run.json";

/// What a run was started with: enough to start it again.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// The run id.
    pub run_id: String,
    /// Agent config (absolute if it was a file; a built-in's name as given otherwise).
    pub agent: PathBuf,
    /// World config.
    pub world: PathBuf,
    /// Component graph.
    #[serde(default)]
    pub graph: Option<PathBuf>,
    /// Seed.
    pub seed: u64,
    /// Trials.
    pub trials: u32,
    /// Steps per trial.
    pub steps: u32,
    /// The trace file, if the run writes one.
    #[serde(default)]
    pub trace: Option<PathBuf>,
}

/// `path` made absolute if it names a file here (a built-in config's name stays as given).
fn absolute_if_file(path: &Path) -> PathBuf {
    if path.exists() {
        std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf())
    } else {
        path.to_path_buf()
    }
}

impl Manifest {
    /// The manifest of `args`' run `run_id`.
    pub fn of(args: &RunArgs, run_id: &str) -> Self {
        Self {
            run_id: run_id.to_owned(),
            agent: absolute_if_file(&args.agent),
            world: absolute_if_file(&args.world),
            graph: args.graph.as_deref().map(absolute_if_file),
            seed: args.seed,
            trials: args.trials,
            steps: args.steps,
            trace: args
                .trace
                .as_deref()
                .map(|p| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf())),
        }
    }

    /// Puts the manifest's run into `args` (what `--resume` goes on with).
    pub fn apply(&self, args: &mut RunArgs) {
        args.agent.clone_from(&self.agent);
        args.world.clone_from(&self.world);
        args.graph.clone_from(&self.graph);
        args.seed = self.seed;
        args.trials = self.trials;
        args.steps = self.steps;
        args.trace.clone_from(&self.trace);
    }
}

/// Opens (creating) the state directory `dir` of a new run and writes its manifest.
pub fn create(dir: &Path, manifest: &Manifest) -> Result<StateDir> {
    let state = StateDir::create(dir)?;
    let bytes = serde_json::to_vec_pretty(manifest)?;
    state.write_atomic(MANIFEST, &bytes)?;
    Ok(state)
}

/// The state directory `dir` of a run to resume: its manifest and newest checkpoint.
pub fn open(dir: &Path) -> Result<(StateDir, Manifest, RunCheckpoint)> {
    let manifest_path = dir.join(MANIFEST);
    let bytes = std::fs::read(&manifest_path).with_context(|| {
        format!(
            "cannot resume from {}: no {MANIFEST} (not a run's state directory?)",
            dir.display()
        )
    })?;
    let manifest: Manifest = serde_json::from_slice(&bytes)
        .with_context(|| format!("reading {}", manifest_path.display()))?;
    let state = StateDir::create(dir)?;
    let Some(checkpoint) = state.load()? else {
        bail!(
            "cannot resume from {}: no checkpoint yet (the run stopped before its first trial)",
            dir.display()
        );
    };
    Ok((state, manifest, checkpoint))
}
