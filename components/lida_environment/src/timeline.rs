//! The world's values over a run: which `[[event]]`s hold and which `[[regime]]`s are on at
//! each step, and the seeded stream of the sensory bit flips.
//!
//! The environment owns time, so the world applies changes itself, from its own count of the
//! steps of the trial: an event at `{ trial = T }` holds from the start of trial T (the scene
//! of that trial is built with it), one at `{ trial = T, step = S }` from the start of cycle S
//! (before that cycle senses and before its physics), and both hold in every later trial too,
//! after each reset. Regimes restart off at each trial (`regime.rs`). The values in force are
//! recomputed from the file's world whenever one of these changes ([`Changes::effective`]), so
//! a change never depends on the ones before it in any other way.
//!
//! Bit flips: with `robot.sensing.flip_probability` p > 0, every bit of a frame (distance
//! sensors, bump, stuck, in layout order) takes one uniform draw from the stream
//! `derive_seed(seed, "sensor_noise", trial)` and reads flipped when it is below p. With p = 0
//! no draw is taken. The frame's ranges stay the true ones; only the bits are noisy.

use crate::WorldError;
use crate::regime::RegimeSwitches;
use lida_core::config::{Changes, WorldConfig};
use lida_core::{BitSet, derive_seed};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Name of the bit-flip stream.
pub const SENSOR_NOISE: &str = "sensor_noise";

/// What changes the world's values, and when.
pub(crate) struct Timeline {
    changes: Changes,
    switches: RegimeSwitches,
    flips: ChaCha8Rng,
    seed: u64,
    trial: u32,
    /// The step of the trial whose changes are applied.
    synced: Option<u32>,
}

impl Timeline {
    /// The events and regimes of `world` (checked here too: an impossible one is an error),
    /// in a run seeded `seed`.
    pub fn new(world: &WorldConfig, seed: u64) -> Result<Self, WorldError> {
        let changes = Changes::compile(world)?;
        Ok(Self {
            switches: RegimeSwitches::new(&changes),
            changes,
            flips: ChaCha8Rng::seed_from_u64(derive_seed(seed, SENSOR_NOISE, 0)),
            seed,
            trial: 0,
            synced: None,
        })
    }

    /// Trial `trial` starts: the values in force at its step 0, from `base` (the file's).
    pub fn start_trial(&mut self, base: &WorldConfig, trial: u32) -> WorldConfig {
        self.trial = trial;
        self.synced = Some(0);
        self.switches.start_trial(self.seed, trial);
        self.flips = ChaCha8Rng::seed_from_u64(derive_seed(self.seed, SENSOR_NOISE, trial));
        if self.changes.is_empty() {
            return base.clone();
        }
        self.changes
            .effective(base, trial, 0, self.switches.switched())
    }

    /// Step `step` of the trial begins (once per step; a repeated call does nothing): the
    /// values in force from now on, if they changed.
    pub fn begin_step(&mut self, base: &WorldConfig, step: u32) -> Option<WorldConfig> {
        if self.synced == Some(step) || self.changes.is_empty() {
            return None;
        }
        self.synced = Some(step);
        let switched = self.switches.step(step);
        (switched || self.changes.event_at(self.trial, step)).then(|| {
            self.changes
                .effective(base, self.trial, step, self.switches.switched())
        })
    }

    /// The events that take effect at `step` of the current trial, in words.
    pub fn events_at(&self, step: u32) -> impl Iterator<Item = &str> {
        let at = (self.trial, step);
        let events = self.changes.events.iter().filter(move |e| e.at == at);
        events.map(|e| e.words.as_str())
    }

    /// The regime in force (`None`: the world has no regimes).
    pub fn regime(&self) -> Option<String> {
        (!self.changes.regimes.is_empty()).then(|| self.changes.label(self.switches.switched()))
    }

    /// Flips each of the first `len` bits with probability `p` (no draw when `p` is 0).
    pub fn flip(&mut self, bits: &mut BitSet, len: usize, p: f64) {
        if p <= 0.0 {
            return;
        }
        for i in 0..len {
            if self.flips.random::<f64>() < p {
                bits.set(i, !bits.get(i));
            }
        }
    }
}
