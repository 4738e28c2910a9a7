//! The Markov switching of a world's `[[regime]]`s, one seeded stream per regime and trial.
//!
//! Each regime is off (the world's own values) or on (its `set`). A trial starts with every
//! regime off. At every step of the trial that is a positive multiple of a regime's
//! `block_steps` (block `i` covers steps `[i·block_steps, (i+1)·block_steps)`), one uniform
//! draw `u` in [0, 1) from its stream decides: `u ≥ stay_probability` switches it (so it
//! switches with probability `1 − stay_probability`). The stream of regime `name` in trial
//! `t` is seeded by `derive_seed(seed, "regime.<name>", t)`: the state does not carry across
//! trials, like everything else, and a regime's draws do not depend on the others.
//!
//! The world runs this process ([`crate::World`]); [`RegimeTrace`] runs the same one for a
//! reader that sees no world (the reward trace), so the two cannot disagree.

use crate::WorldError;
use lida_core::config::{Changes, WorldConfig};
use lida_core::derive_seed;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// One regime's switch.
#[derive(Clone, Debug)]
struct Switch {
    stream: String,
    block_steps: u32,
    stay_probability: f64,
    rng: ChaCha8Rng,
}

/// Every regime's state in one trial, advanced step by step.
#[derive(Clone, Debug)]
pub struct RegimeSwitches {
    switches: Vec<Switch>,
    on: Vec<bool>,
}

impl RegimeSwitches {
    /// The regimes of `changes`, all off, in trial 0 of a run seeded 0.
    pub fn new(changes: &Changes) -> Self {
        let switches: Vec<Switch> = changes
            .regimes
            .iter()
            .map(|r| Switch {
                stream: format!("regime.{}", r.name),
                block_steps: r.block_steps.max(1),
                stay_probability: r.stay_probability,
                rng: ChaCha8Rng::seed_from_u64(0),
            })
            .collect();
        let mut regimes = Self {
            on: vec![false; switches.len()],
            switches,
        };
        regimes.start_trial(0, 0);
        regimes
    }

    /// Trial `trial` of a run seeded `seed` starts: every regime off, every stream restarted.
    pub fn start_trial(&mut self, seed: u64, trial: u32) {
        self.on.iter_mut().for_each(|on| *on = false);
        for s in &mut self.switches {
            s.rng = ChaCha8Rng::seed_from_u64(derive_seed(seed, &s.stream, trial));
        }
    }

    /// Step `step` of the trial begins (call once per step, in order): each regime whose
    /// block ends here draws whether it switches. Returns whether any did.
    pub fn step(&mut self, step: u32) -> bool {
        let mut changed = false;
        for (s, on) in self.switches.iter_mut().zip(&mut self.on) {
            if step > 0 && step.is_multiple_of(s.block_steps) {
                let u: f64 = s.rng.random();
                if u >= s.stay_probability {
                    *on = !*on;
                    changed = true;
                }
            }
        }
        changed
    }

    /// Whether each regime (in file order) is on.
    pub fn switched(&self) -> &[bool] {
        &self.on
    }
}

/// The regime in force at each step of a run, without a world: the process [`crate::World`]
/// runs, for the reward trace (which sees the SMS's outputs, not the world).
#[derive(Clone, Debug)]
pub struct RegimeTrace {
    changes: Changes,
    switches: RegimeSwitches,
    seed: u64,
    trial: Option<u32>,
    /// The label of each step of `trial` so far.
    labels: Vec<String>,
}

impl RegimeTrace {
    /// The regimes of `world` in a run seeded `seed`; `None` when it has none.
    pub fn new(world: &WorldConfig, seed: u64) -> Result<Option<Self>, WorldError> {
        let changes = Changes::compile(world)?;
        if changes.regimes.is_empty() {
            return Ok(None);
        }
        Ok(Some(Self {
            switches: RegimeSwitches::new(&changes),
            changes,
            seed,
            trial: None,
            labels: Vec::new(),
        }))
    }

    /// The regime in force at `step` of `trial` (`base`, a regime's name, or names joined by
    /// `+`). Cheap for steps in order; a trial asked for again is recomputed.
    pub fn label(&mut self, trial: u32, step: u32) -> &str {
        if self.trial != Some(trial) {
            self.trial = Some(trial);
            self.switches.start_trial(self.seed, trial);
            self.labels.clear();
        }
        while self.labels.len() <= step as usize {
            let s = self.labels.len() as u32;
            self.switches.step(s);
            self.labels
                .push(self.changes.label(self.switches.switched()));
        }
        &self.labels[step as usize]
    }
}

#[cfg(test)]
mod tests;
