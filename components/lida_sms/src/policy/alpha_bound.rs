//! `alpha_bound`: the largest step that does not overshoot, learned online (Dabney & Barto,
//! *Adaptive step-size for online temporal difference learning*, AAAI 2012):
//! α ← min(α, 1/|e·(γφ′ − φ)|), a step size shared by all weights, that only ever shrinks.
//! Here in its supervised form, with no bootstrapped next features: α ← min(α, 1/‖x‖²), with
//! ‖x‖² the squared norm of the example's inputs (`x_norm_sq`).
//!
//! **In the tabular SMS it is the constant 1 (alpha0).** The features are one-hot, so ‖x‖² = 1;
//! with the TD form's next features the denominator is |γ·[same entry] − 1|, at most 1, so its
//! bound 1/|…| is at least 1 either way, and α never leaves its start.

use super::{
    LearningRatePolicy, ParamSpec, Params, PolicyFailure, PolicyInfo, Range, Rate, UpdateContext,
};
use lida_core::InvalidConfig;
use lida_core::config::LearningRateConfig;
use serde::{Deserialize, Serialize};

/// The description of `alpha_bound`.
pub const INFO: PolicyInfo = PolicyInfo {
    name: "alpha_bound",
    rule: "α ← min(α, 1/‖x‖²) before each update (‖x‖² = x_norm_sq, 1 in the tabular SMS, where β \
           stays alpha0 = 1), β = α; α starts at alpha0",
    source: "Dabney & Barto, Adaptive step-size for online temporal difference learning, \
             AAAI (2012), the α-bound (supervised form)",
    scoped: false,
    params: &[ParamSpec {
        name: "alpha0",
        default: Some(1.0),
        range: Range::LeftOpen(0.0, 1.0),
        doc: "the initial step size α",
    }],
};

/// The α-bound: one step size for the instance, shrinking to the inverse of the largest ‖x‖².
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AlphaBound {
    /// The current α.
    pub alpha: f64,
}

impl AlphaBound {
    /// Builds it from its config.
    pub fn build(
        config: &LearningRateConfig,
    ) -> Result<Box<dyn LearningRatePolicy>, InvalidConfig> {
        let p = Params::read(&INFO, config)?;
        Ok(Box::new(Self {
            alpha: p.get("alpha0")?,
        }))
    }
}

impl LearningRatePolicy for AlphaBound {
    fn name(&self) -> &str {
        INFO.name
    }

    fn rate(&mut self, ctx: &UpdateContext<'_>) -> Result<Rate, PolicyFailure> {
        if ctx.x_norm_sq > 0.0 {
            self.alpha = self.alpha.min(1.0 / ctx.x_norm_sq);
        }
        Ok(Rate::with_fsm_memory(self.alpha, ctx))
    }

    super::serde_state!();
}

#[cfg(test)]
mod tests {
    use super::super::testing::*;

    #[test]
    fn one_hot_features_keep_it_at_one() {
        let mut p = build("alpha_bound", None, &[]);
        let errors = [(0, 1.0), (1, -50.0), (0, 0.0), (2, 1e6)];
        assert_close(&betas(p.as_mut(), &errors), &[1.0; 4]);
    }

    #[test]
    fn the_bound_is_the_inverse_of_the_largest_squared_norm() {
        let mut p = build("alpha_bound", None, &[]);
        let mut c = ctx(0, 1.0, 0);
        let mut at = |norm: f64| {
            c.x_norm_sq = norm;
            p.rate(&c).unwrap().beta
        };
        assert_close(
            &[at(4.0), at(2.0), at(8.0), at(0.0)],
            &[0.25, 0.25, 0.125, 0.125],
        );
    }
}
