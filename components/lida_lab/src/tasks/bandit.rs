//! Sutton & Barto (*Reinforcement Learning: An Introduction*, 2nd ed., 2018, Exercise 2.5): a
//! 10-armed bandit whose true values q*(a) start equal (0) and each take an independent
//! N(0, 0.01²) random-walk step after every play; a reward is q*(a) + N(0, 1). The agent is
//! ε-greedy (ties broken at random) over estimates Q(a) that start at 0 and learn
//! Q(a) ← Q(a) + β·(R − Q(a)), β from the policy with one entry per arm. The exercise's
//! point: a constant step size (α = 0.1) beats sample averages (β = 1/k) when values drift.
//!
//! Score: the average reward over the second half of the steps; also the fraction of optimal
//! actions there. The walks and the reward noise come from streams of their own, drawn whatever
//! the policy; the agent's exploration from a third.

use super::{Condition, Metric, Outcome, binned, stream};
use crate::learner::{Learner, MakePolicy, Update, normal};
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The score: average reward over the second half, higher is better; picking arms blindly
/// scores the mean of q*, 0 in expectation.
pub const METRIC: Metric = Metric {
    name: "avg_reward",
    higher_is_better: true,
    no_learning: 0.0,
};

/// The task's parameters.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BanditSpec {
    /// Arms (10).
    #[serde(default = "default_arms")]
    pub arms: usize,
    /// Plays per run (10,000).
    #[serde(default = "default_steps")]
    pub steps: u32,
    /// The exploration rates ε, one condition each ([0.1]).
    #[serde(default = "default_epsilon")]
    pub epsilon: Vec<f64>,
    /// The random walk's step standard deviation (0.01).
    #[serde(default = "default_walk")]
    pub walk_sd: f64,
    /// Bins of the β curve (20).
    #[serde(default = "default_bins")]
    pub bins: usize,
}

fn default_arms() -> usize {
    10
}
fn default_steps() -> u32 {
    10_000
}
fn default_epsilon() -> Vec<f64> {
    vec![0.1]
}
fn default_walk() -> f64 {
    0.01
}
fn default_bins() -> usize {
    20
}

impl BanditSpec {
    pub(super) fn validate(&self) -> Result<(), (String, String)> {
        let bad = |f: &str, m: &str| Err((format!("task.{f}"), m.to_owned()));
        if self.arms < 2 {
            return bad("arms", "must be at least 2");
        }
        if self.steps < 2 {
            return bad("steps", "must be at least 2");
        }
        if self.epsilon.is_empty() || self.epsilon.iter().any(|e| !(0.0..=1.0).contains(e)) {
            return bad("epsilon", "must be one or more probabilities in [0, 1]");
        }
        if !(self.walk_sd.is_finite() && self.walk_sd >= 0.0) {
            return bad("walk_sd", "must be a finite number ≥ 0");
        }
        if self.bins == 0 || self.bins > self.steps as usize {
            return bad("bins", "must be between 1 and the steps");
        }
        Ok(())
    }

    pub(super) fn conditions(&self) -> Vec<Condition> {
        (self.epsilon.iter())
            .map(|&e| Condition {
                label: format!("ε={e}"),
                values: BTreeMap::from([("epsilon".into(), e)]),
            })
            .collect()
    }

    pub(super) fn run(&self, condition: &Condition, make: MakePolicy<'_>, seed: u64) -> Outcome {
        let epsilon = condition.values["epsilon"];
        let mut outcome = Outcome::default();
        let mut learner = match make() {
            Ok(policy) => Learner::new("bandit", self.arms, policy),
            Err(e) => return failed(outcome, e.to_string()),
        };
        let (mut walks, mut rewards) = (
            stream(seed, "lab.bandit.walk"),
            stream(seed, "lab.bandit.reward"),
        );
        let mut explore = stream(seed, "lab.bandit.explore");
        let (mut q_star, mut q) = (vec![0.0; self.arms], vec![0.0; self.arms]);
        let half = self.steps / 2;
        let (mut reward_sum, mut optimal) = (0.0, 0u32);
        let mut betas = Vec::with_capacity(self.steps as usize);
        for t in 0..self.steps {
            let arm = choose(&q, epsilon, &mut explore);
            let reward = q_star[arm] + normal(&mut rewards);
            if t >= half {
                reward_sum += reward;
                let best = q_star.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                optimal += u32::from(q_star[arm] == best);
            }
            let delta = reward - q[arm];
            let update = Update {
                entry: arm,
                reward,
                q_before: q[arm],
                delta,
                x: 1.0,
                x_norm_sq: 1.0,
                step: t,
            };
            match learner.rate(&update) {
                Ok(beta) => {
                    q[arm] += beta * delta;
                    betas.push(beta);
                }
                Err(e) => return failed(outcome, e),
            }
            for v in &mut q_star {
                *v += self.walk_sd * normal(&mut walks);
            }
        }
        let n = f64::from(self.steps - half);
        outcome.scores = BTreeMap::from([
            ("avg_reward".into(), reward_sum / n),
            ("optimal".into(), f64::from(optimal) / n),
            (
                "mean_beta".into(),
                betas.iter().sum::<f64>() / betas.len() as f64,
            ),
        ]);
        outcome
            .curves
            .insert("beta".into(), binned(&betas, self.bins));
        outcome
    }
}

/// ε-greedy over `q`, ties among the greedy arms broken uniformly.
fn choose(q: &[f64], epsilon: f64, rng: &mut impl Rng) -> usize {
    if rng.random::<f64>() < epsilon {
        return rng.random_range(0..q.len());
    }
    let best = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let ties: Vec<usize> = (0..q.len()).filter(|&a| q[a] == best).collect();
    ties[rng.random_range(0..ties.len())]
}

fn failed(mut outcome: Outcome, why: String) -> Outcome {
    outcome.failed = Some(why);
    outcome
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn greedy_choice_breaks_ties_among_the_best_only() {
        let mut rng = stream(1, "t");
        let q = [0.0, 2.0, 1.0, 2.0];
        let picks: Vec<usize> = (0..200).map(|_| choose(&q, 0.0, &mut rng)).collect();
        assert!(picks.iter().all(|&a| a == 1 || a == 3));
        assert!(picks.contains(&1) && picks.contains(&3));
    }
}
