//! Sutton (*Adapting bias by gradient descent: an incremental version of delta-bar-delta*,
//! AAAI 1992), Experiment 1: 20 inputs xᵢ ~ N(0, 1); the target y = Σ sᵢ·xᵢ over the first 5
//! (sᵢ = ±1, the other 15 are irrelevant, sᵢ = 0); after every 20 examples one of the 5 sᵢ,
//! chosen at random, flips its sign; no noise. A linear learner ŷ = Σ wᵢ·xᵢ (w starts at 0)
//! updates wᵢ ← wᵢ + βᵢ·δ·xᵢ with δ = y − ŷ. **Every weight has its own policy instance**,
//! asked with the context's `x` = xᵢ and `x_norm_sq` = Σ xⱼ²; all βᵢ are asked before any
//! weight moves. A policy that couples the weights (`autostep`'s normaliser sums over the
//! example) is one instance asked for the whole example, weight i its entry i.
//!
//! Score: the mean of δ² over `measure` examples after `burn_in` (Sutton: 20,000 then 10,000;
//! best LMS ≈ 3.5 at α ≈ 0.04, IDBD ≈ 1.5 at θ ≈ 0.01, its relevant α → ≈ 0.13 and the
//! irrelevant < 0.007). Also the final β of the relevant and the irrelevant weights (means).

use super::{Metric, Outcome, stream};
use crate::learner::{Learner, MakePolicy, Update, normal};
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The score: MSE after the burn-in, lower is better; w = 0 scores E[y²] = 5.
pub const METRIC: Metric = Metric {
    name: "mse",
    higher_is_better: false,
    no_learning: 5.0,
};

/// The number of inputs and of relevant inputs.
const INPUTS: usize = 20;
const RELEVANT: usize = 5;

/// The task's parameters.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TrackingSpec {
    /// Examples before the MSE is measured (20,000).
    #[serde(default = "default_burn_in")]
    pub burn_in: u32,
    /// Examples the MSE is measured over (10,000).
    #[serde(default = "default_measure")]
    pub measure: u32,
    /// Examples between sign flips (20).
    #[serde(default = "default_flip_every")]
    pub flip_every: u32,
}

fn default_burn_in() -> u32 {
    20_000
}
fn default_measure() -> u32 {
    10_000
}
fn default_flip_every() -> u32 {
    20
}

impl TrackingSpec {
    pub(super) fn validate(&self) -> Result<(), (String, String)> {
        if self.measure == 0 {
            return Err(("task.measure".into(), "must be at least 1".into()));
        }
        if self.flip_every == 0 {
            return Err(("task.flip_every".into(), "must be at least 1".into()));
        }
        Ok(())
    }

    pub(super) fn run(&self, make: MakePolicy<'_>, seed: u64) -> Outcome {
        let mut outcome = Outcome::default();
        let mut learners = match learners(make) {
            Ok(l) => l,
            Err(e) => return failed(outcome, e),
        };
        let mut inputs = stream(seed, "lab.tracking.inputs");
        let mut flips = stream(seed, "lab.tracking.flips");
        let mut s = [0.0; INPUTS];
        for v in s.iter_mut().take(RELEVANT) {
            *v = if flips.random::<bool>() { 1.0 } else { -1.0 };
        }
        let (mut w, mut x, mut beta) = ([0.0; INPUTS], [0.0; INPUTS], [0.0; INPUTS]);
        let mut squared = 0.0;
        for t in 0..self.burn_in + self.measure {
            x.iter_mut().for_each(|v| *v = normal(&mut inputs));
            let y: f64 = s.iter().zip(&x).map(|(s, x)| s * x).sum();
            let prediction: f64 = w.iter().zip(&x).map(|(w, x)| w * x).sum();
            let delta = y - prediction;
            if !delta.is_finite() {
                return failed(outcome, format!("the weights diverged at example {t}"));
            }
            if t >= self.burn_in {
                squared += delta * delta;
            }
            let norm: f64 = x.iter().map(|v| v * v).sum();
            let updates: Vec<Update> = (0..INPUTS)
                .map(|i| Update {
                    entry: if learners.len() == 1 { i } else { 0 },
                    reward: y,
                    q_before: prediction,
                    delta,
                    x: x[i],
                    x_norm_sq: norm,
                    step: t,
                })
                .collect();
            if let Err(e) = ask(&mut learners, &updates, &mut beta) {
                return failed(outcome, e);
            }
            for ((w, b), x) in w.iter_mut().zip(&beta).zip(&x) {
                *w += b * delta * x;
            }
            if (t + 1) % self.flip_every == 0 {
                let k = flips.random_range(0..RELEVANT);
                s[k] = -s[k];
            }
        }
        if !squared.is_finite() {
            return failed(
                outcome,
                "the squared error overflowed: the weights diverged".into(),
            );
        }
        let mean = |b: &[f64]| b.iter().sum::<f64>() / b.len() as f64;
        outcome.scores = BTreeMap::from([
            ("mse".into(), squared / f64::from(self.measure)),
            ("beta_relevant".into(), mean(&beta[..RELEVANT])),
            ("beta_irrelevant".into(), mean(&beta[RELEVANT..])),
        ]);
        outcome
    }
}

/// One learner per weight (each its own policy instance), or one learner of 20 entries when
/// the policy couples the weights of an example (Autostep's summed normaliser).
fn learners(make: MakePolicy<'_>) -> Result<Vec<Learner>, String> {
    let first = make().map_err(|e| e.to_string())?;
    if first.couples_weights() {
        return Ok(vec![Learner::new("w", INPUTS, first)]);
    }
    let mut all = vec![Learner::new("w0", 1, first)];
    for i in 1..INPUTS {
        let p = make().map_err(|e| e.to_string())?;
        all.push(Learner::new(&format!("w{i}"), 1, p));
    }
    Ok(all)
}

/// Every weight's β for the example `updates`, into `beta`.
fn ask(learners: &mut [Learner], updates: &[Update], beta: &mut [f64]) -> Result<(), String> {
    if let [one] = learners {
        beta.copy_from_slice(&one.rate_example(updates)?);
        return Ok(());
    }
    for ((learner, u), b) in learners.iter_mut().zip(updates).zip(beta.iter_mut()) {
        *b = learner.rate(u)?;
    }
    Ok(())
}

fn failed(mut outcome: Outcome, why: String) -> Outcome {
    outcome.failed = Some(why);
    outcome
}
