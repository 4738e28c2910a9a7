//! `consistency`: β is how consistent an entry's recent errors are, weighted by their size:
//! β = |m| / a, with m = Σ λ^j·δ₋ⱼ and a = Σ λ^j·|δ₋ⱼ| over the entry's earlier errors (β0 before
//! any). Errors that agree in sign *and* in mass give β near 1 (the target has moved: follow
//! it); errors whose signed mass cancels give β near 0 (noise: average it), whatever the share
//! of each sign.
//!
//! This project's rule, from docs/findings.md ("Why β saturates in the box task"): there the
//! pusher's errors share the previous error's sign 87–91% of the time within an entry in a
//! stationary arena, because its rewards are skewed (+1 often, −3 rarely): 80% of its errors
//! are small and positive, a few large and negative, and their mean is near 0. The paper's
//! sign count reads that as a stable world and takes β to 1; the signed mass does not.

use super::{
    Entries, LearningRatePolicy, ParamSpec, Params, PolicyFailure, PolicyInfo, Range, Rate,
    UpdateContext,
};
use lida_core::InvalidConfig;
use lida_core::config::LearningRateConfig;
use serde::{Deserialize, Serialize};

/// The description of `consistency`.
pub const INFO: PolicyInfo = PolicyInfo {
    name: "consistency",
    rule: "per entry: β = |m| / a (beta0 while a = 0); then m ← lambda·m + δ, a ← lambda·a + |δ|",
    source: "this project: docs/findings.md, \"Why β saturates in the box task\" (skewed \
             rewards make the errors' signs persist in a stationary world; their signed mass \
             does not)",
    scoped: false,
    params: &[
        ParamSpec {
            name: "beta0",
            default: Some(0.5),
            range: Range::Closed(0.0, 1.0),
            doc: "β of an entry without errors yet",
        },
        ParamSpec {
            name: "lambda",
            default: Some(0.9),
            range: Range::Closed(0.0, 1.0),
            doc: "λ: the weight of the past per error (0.9: about the last 10 errors)",
        },
    ],
};

/// An entry's signed and absolute error mass.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Mass {
    /// m = Σ λ^j·δ.
    pub signed: f64,
    /// a = Σ λ^j·|δ|.
    pub absolute: f64,
}

/// The consistency of each entry's recent errors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Consistency {
    /// β before an entry's first error.
    pub beta0: f64,
    /// λ.
    pub lambda: f64,
    /// Each entry's masses.
    pub mass: Entries<Mass>,
}

impl Consistency {
    /// Builds it from its config.
    pub fn build(
        config: &LearningRateConfig,
    ) -> Result<Box<dyn LearningRatePolicy>, InvalidConfig> {
        let p = Params::read(&INFO, config)?;
        Ok(Box::new(Self {
            beta0: p.get("beta0")?,
            lambda: p.get("lambda")?,
            mass: Entries::default(),
        }))
    }
}

impl LearningRatePolicy for Consistency {
    fn name(&self) -> &str {
        INFO.name
    }

    fn rate(&mut self, ctx: &UpdateContext<'_>) -> Result<Rate, PolicyFailure> {
        let mass = self.mass.get_or(ctx.entry, Mass::default);
        let beta = if mass.absolute > 0.0 {
            // |m| ≤ a; min() only guards the last bit of rounding.
            (mass.signed.abs() / mass.absolute).min(1.0)
        } else {
            self.beta0
        };
        if !ctx.delta.is_nan() {
            mass.signed = self.lambda * mass.signed + ctx.delta;
            mass.absolute = self.lambda * mass.absolute + ctx.delta.abs();
        }
        Ok(Rate::with_fsm_memory(beta, ctx))
    }

    super::serde_state!();
}

#[cfg(test)]
mod tests {
    use super::super::testing::*;

    #[test]
    fn beta_is_the_signed_mass_over_the_absolute_mass_per_entry() {
        let mut p = build("consistency", None, &[("lambda", 0.5)]);
        // entry 0: δ = 2: β0 = 0.5, then m = 2, a = 2;
        //          δ = −1: β = 2/2 = 1, then m = 1 − 1 = 0, a = 1 + 1 = 2;
        // entry 1: δ = 5: β0 = 0.5, whatever entry 0 saw;
        // entry 0: δ = 4: β = 0/2 = 0, then m = 4, a = 5;
        //          δ = 0: β = 4/5 = 0.8, then m = 2, a = 2.5;
        //          δ = 1: β = 2/2.5 = 0.8.
        let got = betas(
            p.as_mut(),
            &[(0, 2.0), (0, -1.0), (1, 5.0), (0, 4.0), (0, 0.0), (0, 1.0)],
        );
        assert_close(&got, &[0.5, 1.0, 0.5, 0.0, 0.8, 0.8]);
    }

    #[test]
    fn skewed_noise_gives_a_low_beta_and_a_drift_a_high_one() {
        // +1 four times, then −4: 80% of the signs agree, the mass cancels (λ = 1: plain sums).
        let mut p = build("consistency", None, &[("lambda", 1.0), ("beta0", 0.3)]);
        let got = betas(
            p.as_mut(),
            &[(0, 1.0), (0, 1.0), (0, 1.0), (0, 1.0), (0, -4.0), (0, 1.0)],
        );
        // β0, 1/1, 2/2, 3/3, 4/4, then m = 0, a = 8: 0.
        assert_close(&got, &[0.3, 1.0, 1.0, 1.0, 1.0, 0.0]);
    }
}
