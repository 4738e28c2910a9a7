//! `constant`: β fixed for the whole run (the paper's conditions 3–5, β = 0.1, 0.5, 0.9).

use super::{
    LearningRatePolicy, ParamSpec, Params, PolicyFailure, PolicyInfo, Range, Rate, UpdateContext,
};
use lida_core::InvalidConfig;
use lida_core::config::LearningRateConfig;
use serde::{Deserialize, Serialize};

/// The description of `constant`.
pub const INFO: PolicyInfo = PolicyInfo {
    name: "constant",
    rule: "β = beta",
    source: "Modeling Sensorimotor Learning in LIDA Using a Dynamic Learning Rate, section 4 (the constant conditions)",
    scoped: false,
    params: &[ParamSpec {
        name: "beta",
        default: None,
        range: Range::Closed(0.0, 1.0),
        doc: "the learning rate",
    }],
};

/// β fixed for the whole run.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Constant {
    /// The learning rate.
    pub beta: f64,
}

impl Constant {
    /// Builds it from its config.
    pub fn build(
        config: &LearningRateConfig,
    ) -> Result<Box<dyn LearningRatePolicy>, InvalidConfig> {
        let p = Params::read(&INFO, config)?;
        Ok(Box::new(Self {
            beta: p.get("beta")?,
        }))
    }
}

impl LearningRatePolicy for Constant {
    fn name(&self) -> &str {
        INFO.name
    }

    fn rate(&mut self, ctx: &UpdateContext<'_>) -> Result<Rate, PolicyFailure> {
        Ok(Rate::with_fsm_memory(self.beta, ctx))
    }

    super::serde_state!();
}

#[cfg(test)]
mod tests {
    use super::super::testing::*;

    #[test]
    fn beta_ignores_the_errors() {
        let mut p = build("constant", None, &[("beta", 0.1)]);
        assert_eq!(
            betas(p.as_mut(), &[(0, 1.0), (0, -3.0), (1, 0.0)]),
            [0.1; 3]
        );
    }
}
