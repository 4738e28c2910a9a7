//! Herzfeld, Vaswani, Marko & Shadmehr (*A memory of errors in sensorimotor learning*, Science
//! 345, 2014): a perturbation p ∈ {−1, +1} that persists from one trial to the next with
//! probability z (z = 0.9: a slowly switching world; 0.1: one that switches nearly every trial).
//! The learner's estimate x follows x ← x + β·e with the observed error e = p − x + N(0, σ²).
//! People raise their error sensitivity β when z is high and lower it when z is low.
//!
//! Each trial: the score adds (p − x)², the estimate's error before the update (the observed
//! error's square exceeds it by σ² on average); β is asked with δ = e (target p + noise,
//! estimate x); then p persists with probability z. p starts at ±1 with equal odds, x at 0.
//! The perturbation and the noise come from streams of their own, drawn whatever the policy.

use super::{Condition, Metric, Outcome, binned, stream};
use crate::learner::{Learner, MakePolicy, Update, normal};
use crate::signs::SignStats;
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The score: mean squared error of the estimate, lower is better; x = 0 scores 1.
pub const METRIC: Metric = Metric {
    name: "mse",
    higher_is_better: false,
    no_learning: 1.0,
};

/// The task's parameters.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct HerzfeldSpec {
    /// Trials per run (2000).
    #[serde(default = "default_trials")]
    pub trials: u32,
    /// The persistence probabilities, one condition each ([0.9, 0.5, 0.1]).
    #[serde(default = "default_z")]
    pub z: Vec<f64>,
    /// The noise's standard deviations σ, one condition each ([0, 0.5]).
    #[serde(default = "default_noise")]
    pub noise_sd: Vec<f64>,
    /// Bins of the β curve (20: 100 trials each).
    #[serde(default = "default_bins")]
    pub bins: usize,
    /// Constant biases b added to the perturbation (p = b ± 1), one condition each; none by
    /// default (then the conditions and their labels are z and σ alone, b = 0).
    #[serde(default)]
    pub bias: Vec<f64>,
}

fn default_trials() -> u32 {
    2000
}
fn default_z() -> Vec<f64> {
    vec![0.9, 0.5, 0.1]
}
fn default_noise() -> Vec<f64> {
    vec![0.0, 0.5]
}
fn default_bins() -> usize {
    20
}

impl HerzfeldSpec {
    pub(super) fn validate(&self) -> Result<(), (String, String)> {
        let bad = |f: &str, m: &str| Err((format!("task.{f}"), m.to_owned()));
        if self.trials == 0 {
            return bad("trials", "must be at least 1");
        }
        if self.z.is_empty() || self.z.iter().any(|z| !(0.0..=1.0).contains(z)) {
            return bad("z", "must be one or more probabilities in [0, 1]");
        }
        if self.noise_sd.is_empty() || self.noise_sd.iter().any(|s| !(s.is_finite() && *s >= 0.0)) {
            return bad("noise_sd", "must be one or more finite numbers ≥ 0");
        }
        if self.bias.iter().any(|b| !b.is_finite()) {
            return bad("bias", "must be finite numbers");
        }
        if self.bins == 0 || self.bins > self.trials as usize {
            return bad("bins", "must be between 1 and the trials");
        }
        Ok(())
    }

    pub(super) fn conditions(&self) -> Vec<Condition> {
        let mut out = Vec::new();
        for &sd in &self.noise_sd {
            for &z in &self.z {
                let values = BTreeMap::from([("z".into(), z), ("noise_sd".into(), sd)]);
                if self.bias.is_empty() {
                    out.push(Condition {
                        label: format!("z={z} σ={sd}"),
                        values: values.clone(),
                    });
                }
                for &b in &self.bias {
                    let mut values = values.clone();
                    values.insert("bias".into(), b);
                    out.push(Condition {
                        label: format!("z={z} σ={sd} b={b}"),
                        values,
                    });
                }
            }
        }
        out
    }

    pub(super) fn run(&self, condition: &Condition, make: MakePolicy<'_>, seed: u64) -> Outcome {
        let (z, sd) = (condition.values["z"], condition.values["noise_sd"]);
        let bias = condition.values.get("bias").copied().unwrap_or(0.0);
        let mut outcome = Outcome::default();
        let mut learner = match make() {
            Ok(policy) => Learner::new("estimate", 1, policy),
            Err(e) => return failed(outcome, e.to_string()),
        };
        let mut switching = stream(seed, "lab.herzfeld.perturbation");
        let mut noise = stream(seed, "lab.herzfeld.noise");
        let mut p = if switching.random::<bool>() {
            1.0
        } else {
            -1.0
        };
        let (mut x, mut squared) = (0.0_f64, 0.0);
        let mut betas = Vec::with_capacity(self.trials as usize);
        let mut signs = SignStats::default();
        let mut tiny = Tiny::default();
        for t in 0..self.trials {
            squared += (bias + p - x) * (bias + p - x);
            let observed = bias
                + p
                + if sd > 0.0 {
                    sd * normal(&mut noise)
                } else {
                    0.0
                };
            let delta = observed - x;
            let update = Update {
                entry: 0,
                reward: observed,
                q_before: x,
                delta,
                x: 1.0,
                x_norm_sq: 1.0,
                step: t,
            };
            let beta = match learner.rate(&update) {
                Ok(beta) => beta,
                Err(e) => return failed(outcome, e),
            };
            signs.push(delta);
            tiny.push(delta);
            betas.push(beta);
            x += beta * delta;
            if switching.random::<f64>() >= z {
                p = -p;
            }
        }
        let n = f64::from(self.trials);
        let scores = [
            ("mse", squared / n),
            ("mean_beta", betas.iter().sum::<f64>() / n),
            ("final_beta", betas.last().copied().unwrap_or(f64::NAN)),
            ("p_same", signs.p_same()),
            ("sign_lag1", signs.lag1()),
            ("t_drift", signs.t_drift()),
            ("tiny_errors", tiny.share()),
        ];
        outcome.scores = scores.iter().map(|(k, v)| (k.to_string(), *v)).collect();
        outcome
            .curves
            .insert("beta".into(), binned(&betas, self.bins));
        outcome
    }
}

/// Counts the nonzero errors and those below [`Tiny::BELOW`] in size: float residues of an
/// estimate updated at β ≈ 1 (the paper's rule counts them as errors).
#[derive(Default)]
struct Tiny {
    nonzero: u32,
    tiny: u32,
}

impl Tiny {
    const BELOW: f64 = 1e-6;

    fn push(&mut self, delta: f64) {
        if delta != 0.0 && !delta.is_nan() {
            self.nonzero += 1;
            self.tiny += u32::from(delta.abs() < Self::BELOW);
        }
    }

    /// The share of nonzero errors below 1e-6 (NaN without errors).
    fn share(&self) -> f64 {
        f64::from(self.tiny) / f64::from(self.nonzero)
    }
}

fn failed(mut outcome: Outcome, why: String) -> Outcome {
    outcome.failed = Some(why);
    outcome
}

#[cfg(test)]
mod tests {
    use super::*;
    use lida_core::config::LearningRateConfig;
    use lida_sms::PolicyRegistry;

    fn run(policy: &str, params: &[(&str, f64)], z: f64, sd: f64, seed: u64) -> Outcome {
        let mut c = LearningRateConfig::named(policy);
        c.params = params.iter().map(|(k, v)| (k.to_string(), *v)).collect();
        let registry = PolicyRegistry::with_builtins();
        let make = || registry.build(&c);
        let spec = HerzfeldSpec {
            trials: 400,
            z: vec![z],
            noise_sd: vec![sd],
            bins: 4,
            bias: vec![],
        };
        spec.run(&spec.conditions()[0], &make, seed)
    }

    #[test]
    fn beta_one_tracks_a_persistent_perturbation_exactly() {
        // z = 1, σ = 0: one error of 1 at the first trial, then x = p and no error.
        let o = run("constant", &[("beta", 1.0)], 1.0, 0.0, 3);
        assert_eq!(o.scores["mse"], 1.0 / 400.0);
        assert_eq!(o.scores["t_drift"], 1.0 / 400.0);
        // β = 0 never moves x: every trial's error is 1.
        assert_eq!(
            run("constant", &[("beta", 0.0)], 0.5, 0.0, 3).scores["mse"],
            1.0
        );
    }

    #[test]
    fn the_same_seed_gives_every_policy_the_same_perturbations() {
        let a = run("constant", &[("beta", 0.0)], 0.9, 0.5, 7);
        let b = run("constant", &[("beta", 0.0)], 0.9, 0.5, 7);
        assert_eq!(a, b);
        // With β = 0 the errors are p + noise, whose signs persist about as p does.
        assert!(a.scores["p_same"] > 0.6, "{:?}", a.scores);
        assert_ne!(a, run("constant", &[("beta", 0.0)], 0.9, 0.5, 8));
    }
}
