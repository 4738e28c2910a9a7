//! `pearce_hall`: associability per entry, raised by surprising errors and lowered by expected
//! ones (Pearce & Hall, *A model for Pavlovian learning*, Psychological Review 87, 1980; the
//! hybrid form of Li, Schiller, Schoenbaum, Phelps & Daw, *Differential roles of human
//! striatum and amygdala in associative learning*, Nature Neuroscience 14, 2011):
//! β = min(1, κα), then α ← η·min(1, |δ|/scale) + (1 − η)·α.

use super::{
    Entries, LearningRatePolicy, ParamSpec, Params, PolicyFailure, PolicyInfo, Range, Rate,
    UpdateContext,
};
use lida_core::InvalidConfig;
use lida_core::config::LearningRateConfig;
use serde::{Deserialize, Serialize};

/// The description of `pearce_hall`.
pub const INFO: PolicyInfo = PolicyInfo {
    name: "pearce_hall",
    rule: "per entry: β = min(1, kappa·α); after the update α ← eta·min(1, |δ|/scale) + (1 − eta)·α; \
           α starts at alpha0",
    source: "Pearce & Hall, Psychological Review 87 (1980); hybrid form as in Li et al., \
             Nature Neuroscience 14 (2011)",
    scoped: false,
    params: &[
        ParamSpec {
            name: "alpha0",
            default: Some(1.0),
            range: Range::Closed(0.0, 1.0),
            doc: "an entry's initial associability α",
        },
        ParamSpec {
            name: "eta",
            default: Some(0.3),
            range: Range::Closed(0.0, 1.0),
            doc: "η: how fast α follows the surprise |δ|",
        },
        ParamSpec {
            name: "kappa",
            default: Some(1.0),
            range: Range::AtLeast(0.0),
            doc: "κ: β per unit of associability",
        },
        ParamSpec {
            name: "scale",
            default: Some(3.0),
            range: Range::Above(0.0),
            doc: "|δ| at which the surprise saturates at 1",
        },
    ],
};

/// Pearce–Hall associability per entry.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PearceHall {
    /// Initial α.
    pub alpha0: f64,
    /// η.
    pub eta: f64,
    /// κ.
    pub kappa: f64,
    /// Surprise scale.
    pub scale: f64,
    /// Each entry's α.
    pub alpha: Entries<f64>,
}

impl PearceHall {
    /// Builds it from its config.
    pub fn build(
        config: &LearningRateConfig,
    ) -> Result<Box<dyn LearningRatePolicy>, InvalidConfig> {
        let p = Params::read(&INFO, config)?;
        Ok(Box::new(Self {
            alpha0: p.get("alpha0")?,
            eta: p.get("eta")?,
            kappa: p.get("kappa")?,
            scale: p.get("scale")?,
            alpha: Entries::default(),
        }))
    }
}

impl LearningRatePolicy for PearceHall {
    fn name(&self) -> &str {
        INFO.name
    }

    fn rate(&mut self, ctx: &UpdateContext<'_>) -> Result<Rate, PolicyFailure> {
        let alpha0 = self.alpha0;
        let alpha = self.alpha.get_or(ctx.entry, || alpha0);
        let beta = (self.kappa * *alpha).min(1.0);
        let surprise = (ctx.delta.abs() / self.scale).min(1.0);
        *alpha = self.eta * surprise + (1.0 - self.eta) * *alpha;
        Ok(Rate::with_fsm_memory(beta, ctx))
    }

    super::serde_state!();
}

#[cfg(test)]
mod tests {
    use super::super::testing::*;

    #[test]
    fn associability_follows_surprise_per_entry() {
        let mut p = build("pearce_hall", None, &[]);
        // entry 0: δ = 6 (α stays 1), −1.5 (α = 0.3·0.5 + 0.7 = 0.85), 0 (α = 0.595);
        // entry 1 starts at 1 whatever entry 0 saw.
        let got = betas(
            p.as_mut(),
            &[(0, 6.0), (0, -1.5), (1, 0.0), (0, 0.0), (0, 3.0)],
        );
        assert_close(&got, &[1.0, 1.0, 1.0, 0.85, 0.595]);
        let mut p = build(
            "pearce_hall",
            None,
            &[("alpha0", 0.2), ("kappa", 2.0), ("eta", 0.5)],
        );
        // β = 0.4; α = 0.5·(1.5/3) + 0.5·0.2 = 0.35, β = 0.7; α = 0.5 + 0.175, β = min(1, 1.35).
        let got = betas(p.as_mut(), &[(0, 1.5), (0, -9.0), (0, 0.0)]);
        assert_close(&got, &[0.4, 0.7, 1.0]);
    }
}
