//! `visit_count`: a polynomial learning rate per entry, β = beta0 · (k + 1)^(−ω), k the entry's
//! earlier updates (Even-Dar & Mansour, *Learning Rates for Q-learning*, JMLR 5, 2003).

use super::{
    LearningRatePolicy, ParamSpec, Params, PolicyFailure, PolicyInfo, Range, Rate, UpdateContext,
};
use lida_core::InvalidConfig;
use lida_core::config::LearningRateConfig;
use serde::{Deserialize, Serialize};

/// The description of `visit_count`.
pub const INFO: PolicyInfo = PolicyInfo {
    name: "visit_count",
    rule: "β = beta0 · (k + 1)^(−omega), k = the entry's earlier updates",
    source: "Even-Dar & Mansour, Learning Rates for Q-learning, JMLR 5 (2003)",
    scoped: false,
    params: &[
        ParamSpec {
            name: "beta0",
            default: Some(1.0),
            range: Range::Closed(0.0, 1.0),
            doc: "β of an entry's first update",
        },
        ParamSpec {
            name: "omega",
            default: Some(0.8),
            range: Range::AtLeast(0.0),
            doc: "ω: the exponent of the decay with visits",
        },
    ],
};

/// β = beta0 · (k + 1)^(−ω). Its only state is the SMS's visit count of the entry.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct VisitCount {
    /// β of the first update.
    pub beta0: f64,
    /// ω.
    pub omega: f64,
}

impl VisitCount {
    /// Builds it from its config.
    pub fn build(
        config: &LearningRateConfig,
    ) -> Result<Box<dyn LearningRatePolicy>, InvalidConfig> {
        let p = Params::read(&INFO, config)?;
        Ok(Box::new(Self {
            beta0: p.get("beta0")?,
            omega: p.get("omega")?,
        }))
    }
}

impl LearningRatePolicy for VisitCount {
    fn name(&self) -> &str {
        INFO.name
    }

    fn rate(&mut self, ctx: &UpdateContext<'_>) -> Result<Rate, PolicyFailure> {
        let k = ctx.visits as f64;
        Ok(Rate::with_fsm_memory(
            self.beta0 * (k + 1.0).powf(-self.omega),
            ctx,
        ))
    }

    super::serde_state!();
}

#[cfg(test)]
mod tests {
    use super::super::testing::*;

    #[test]
    fn beta_falls_with_the_entrys_visits() {
        let mut p = build("visit_count", None, &[]);
        // entry 0 visits 0, 1, 2; entry 1 visit 0. 2^-0.8 = 0.5743491774985174,
        // 3^-0.8 = 0.41524364653850576
        let got = betas(p.as_mut(), &[(0, 1.0), (0, -1.0), (1, 2.0), (0, 0.0)]);
        assert_close(
            &got,
            &[1.0, 0.574_349_177_498_517_4, 1.0, 0.415_243_646_538_505_76],
        );
        let mut p = build("visit_count", None, &[("beta0", 0.5), ("omega", 1.0)]);
        assert_close(
            &betas(p.as_mut(), &[(0, 1.0), (0, 1.0), (0, 1.0)]),
            &[0.5, 0.25, 0.5 / 3.0],
        );
    }
}
