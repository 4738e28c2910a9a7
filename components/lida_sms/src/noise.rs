//! Gaussian noise on an FSM's rewards (`sms.fsm.<name>.rewards.noise_sd`): every reward the
//! FSM earns gets `noise_sd · z` added, z standard normal, from a stream of its own seeded by
//! `derive_seed(seed, "reward_noise.<fsm>", trial)` and restarted each trial.
//!
//! z comes from Box–Muller on the ChaCha8 stream: two uniform draws per sample, the second
//! normal of the pair not kept (so a sample depends on nothing but its own two draws). With
//! `noise_sd = 0` no draw is taken and the reward is returned unchanged, bit for bit.

use lida_core::{InvalidConfig, derive_seed};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The reward noise of one FSM.
#[derive(Clone, Debug)]
pub struct RewardNoise {
    sd: f64,
    stream: String,
    rng: ChaCha8Rng,
}

impl RewardNoise {
    /// The noise of FSM `fsm` with standard deviation `sd` (config at `path`, a finite
    /// number ≥ 0), in trial 0 of a run seeded `seed`.
    pub fn new(path: &str, fsm: &str, sd: f64, seed: u64) -> Result<Self, InvalidConfig> {
        if !(sd.is_finite() && sd >= 0.0) {
            return Err(InvalidConfig::new(
                path,
                format!("must be a finite number ≥ 0, got {sd}"),
            ));
        }
        let stream = format!("reward_noise.{fsm}");
        let rng = ChaCha8Rng::seed_from_u64(derive_seed(seed, &stream, 0));
        Ok(Self { sd, stream, rng })
    }

    /// Restarts the stream for `trial`.
    pub fn start_trial(&mut self, seed: u64, trial: u32) {
        self.rng = ChaCha8Rng::seed_from_u64(derive_seed(seed, &self.stream, trial));
    }

    /// `reward` with this cycle's noise added (unchanged without noise).
    pub fn perturb(&mut self, reward: f64) -> f64 {
        if self.sd == 0.0 {
            return reward;
        }
        // u1 in (0, 1], so that its logarithm is finite.
        let u1 = 1.0 - self.rng.random::<f64>();
        let u2 = self.rng.random::<f64>();
        let z = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
        reward + self.sd * z
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_has_the_configured_spread_and_repeats_by_trial() {
        let mut noise = RewardNoise::new("x", "pusher", 0.5, 7).unwrap();
        let samples: Vec<f64> = (0..20_000).map(|_| noise.perturb(1.0)).collect();
        let n = samples.len() as f64;
        let mean = samples.iter().sum::<f64>() / n;
        let var = samples.iter().map(|s| (s - mean).powi(2)).sum::<f64>() / (n - 1.0);
        // Standard errors: 0.5/√n ≈ 0.0035 for the mean, ≈ 0.0025 for the sd.
        assert!((mean - 1.0).abs() < 0.015, "{mean}");
        assert!((var.sqrt() - 0.5).abs() < 0.012, "{}", var.sqrt());
        noise.start_trial(7, 0);
        assert_eq!(
            noise.perturb(1.0),
            samples[0],
            "trial 0 again, same first draw"
        );
        noise.start_trial(7, 1);
        assert_ne!(noise.perturb(1.0), samples[0]);
    }

    #[test]
    fn no_noise_takes_no_draw_and_changes_nothing() {
        let mut noise = RewardNoise::new("x", "pusher", 0.0, 7).unwrap();
        assert_eq!(noise.perturb(-0.0).to_bits(), (-0.0f64).to_bits());
        assert!(RewardNoise::new("x", "pusher", -1.0, 7).is_err());
        assert!(RewardNoise::new("x", "pusher", f64::NAN, 7).is_err());
    }
}
