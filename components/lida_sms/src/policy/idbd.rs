//! `idbd`: Incremental Delta-Bar-Delta with one-hot features, a log learning rate per entry
//! adapted by meta-gradient descent (Sutton, *Adapting bias by gradient descent: an incremental
//! version of delta-bar-delta*, AAAI 1992): L ← min(0, L + μ·δ·x·h), β = e^L; after the update
//! h ← h·max(0, 1 − β·x²) + β·δ·x, with x the weight's input (1 in the tabular SMS, where this
//! is L ← min(0, L + μ·δ·h), h ← h·max(0, 1 − β) + β·δ). Sutton's L is not capped; the cap
//! at 0 keeps β ≤ 1, as every policy's β must be.

use super::{
    Entries, LearningRatePolicy, ParamSpec, Params, PolicyFailure, PolicyInfo, Range, Rate,
    UpdateContext,
};
use lida_core::InvalidConfig;
use lida_core::config::LearningRateConfig;
use serde::{Deserialize, Serialize};

/// The description of `idbd`.
pub const INFO: PolicyInfo = PolicyInfo {
    name: "idbd",
    rule: "per entry: L ← min(0, L + mu·δ·x·h), β = e^L; after the update \
           h ← h·max(0, 1 − β·x²) + β·δ·x (x = 1 in the tabular SMS); L starts at ln(beta0), h at 0",
    source: "Sutton, Adapting bias by gradient descent: an incremental version of \
             delta-bar-delta, AAAI (1992)",
    scoped: false,
    params: &[
        ParamSpec {
            name: "beta0",
            default: Some(0.5),
            range: Range::LeftOpen(0.0, 1.0),
            doc: "an entry's initial β (L starts at its log)",
        },
        ParamSpec {
            name: "mu",
            default: Some(0.01),
            range: Range::AtLeast(0.0),
            doc: "μ: the meta learning rate of L",
        },
    ],
};

/// An entry's log rate L and trace h.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct IdbdEntry {
    /// L = ln β.
    pub log_beta: f64,
    /// h: the decaying trace of recent updates.
    pub h: f64,
}

/// IDBD per entry.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Idbd {
    /// Initial β.
    pub beta0: f64,
    /// μ.
    pub mu: f64,
    /// Each entry's L and h.
    pub entries: Entries<IdbdEntry>,
}

impl Idbd {
    /// Builds it from its config.
    pub fn build(
        config: &LearningRateConfig,
    ) -> Result<Box<dyn LearningRatePolicy>, InvalidConfig> {
        let p = Params::read(&INFO, config)?;
        Ok(Box::new(Self {
            beta0: p.get("beta0")?,
            mu: p.get("mu")?,
            entries: Entries::default(),
        }))
    }
}

impl LearningRatePolicy for Idbd {
    fn name(&self) -> &str {
        INFO.name
    }

    fn rate(&mut self, ctx: &UpdateContext<'_>) -> Result<Rate, PolicyFailure> {
        let log_beta0 = self.beta0.ln();
        let e = self.entries.get_or(ctx.entry, || IdbdEntry {
            log_beta: log_beta0,
            h: 0.0,
        });
        let (delta, x) = (ctx.delta, ctx.x);
        e.log_beta = (e.log_beta + self.mu * delta * x * e.h).min(0.0);
        let beta = e.log_beta.exp();
        e.h = e.h * (1.0 - beta * x * x).max(0.0) + beta * delta * x;
        Ok(Rate::with_fsm_memory(beta, ctx))
    }

    super::serde_state!();
}

#[cfg(test)]
mod tests {
    use super::super::testing::*;

    #[test]
    fn the_log_rate_follows_the_correlation_of_errors() {
        let mut p = build("idbd", None, &[]);
        // δ = 2: β = 0.5, h = 1. δ = 3: L = ln 0.5 + 0.03, h = (1 − β) + 3β = 1 + 2β.
        // δ = −1: L −= 0.01·h.
        let b2 = 0.5 * 0.03_f64.exp();
        let b3 = 0.5 * (0.03 - 0.01 * (1.0 + 2.0 * b2)).exp();
        let got = betas(p.as_mut(), &[(0, 2.0), (1, 7.0), (0, 3.0), (0, -1.0)]);
        assert_close(&got, &[0.5, 0.5, b2, b3]);
        let mut p = build("idbd", None, &[("mu", 0.5)]);
        // δ = 3: L = ln 0.5 + 1.5 > 0 → 0, β = 1, h = 3; δ = −1: L = −1.5.
        let got = betas(p.as_mut(), &[(0, 2.0), (0, 3.0), (0, -1.0)]);
        assert_close(&got, &[0.5, 1.0, (-1.5_f64).exp()]);
    }

    #[test]
    fn an_input_scales_the_gradient_and_the_trace() {
        // Sutton's linear form with x = 2: β0 = 0.05, μ = 0.1. δ = 1: L = ln 0.05, β = 0.05,
        // h = 0·(1 − 0.2) + 0.05·1·2 = 0.1. δ = −1: L = ln 0.05 + 0.1·(−1)·2·0.1 = ln 0.05 − 0.02.
        let mut p = build("idbd", None, &[("beta0", 0.05), ("mu", 0.1)]);
        let mut c = ctx(0, 1.0, 0);
        c.x = 2.0;
        assert_close(&[p.rate(&c).unwrap().beta], &[0.05]);
        c.delta = -1.0;
        let want = 0.05 * (-0.02_f64).exp();
        assert!((p.rate(&c).unwrap().beta - want).abs() < 1e-15);
    }
}
