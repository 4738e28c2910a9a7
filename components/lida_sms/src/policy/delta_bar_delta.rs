//! `delta_bar_delta`: a learning rate per entry that grows while the error keeps its sign and
//! shrinks when it flips (Jacobs, *Increased rates of convergence through learning rate
//! adaptation*, Neural Networks 1, 1988). The update uses β = b; afterwards, with g = δ·x the
//! weight's gradient (δ in the tabular SMS, x = 1), if g·δ̄ > 0, b ← min(1, b + κ); if
//! g·δ̄ < 0, b ← (1 − φ)·b; then δ̄ ← (1 − θ)·g + θ·δ̄.

use super::{
    Entries, LearningRatePolicy, ParamSpec, Params, PolicyFailure, PolicyInfo, Range, Rate,
    UpdateContext,
};
use lida_core::InvalidConfig;
use lida_core::config::LearningRateConfig;
use serde::{Deserialize, Serialize};

/// The description of `delta_bar_delta`.
pub const INFO: PolicyInfo = PolicyInfo {
    name: "delta_bar_delta",
    rule: "per entry: β = b; then with g = δ·x (x = 1 in the tabular SMS): if g·δ̄ > 0: \
           b ← min(1, b + kappa), if g·δ̄ < 0: b ← (1 − phi)·b; δ̄ ← (1 − theta)·g + theta·δ̄; \
           b starts at beta0, δ̄ at 0",
    source: "Jacobs, Increased rates of convergence through learning rate adaptation, \
             Neural Networks 1 (1988)",
    scoped: false,
    params: &[
        ParamSpec {
            name: "beta0",
            default: Some(0.5),
            range: Range::Closed(0.0, 1.0),
            doc: "an entry's initial β",
        },
        ParamSpec {
            name: "kappa",
            default: Some(0.05),
            range: Range::AtLeast(0.0),
            doc: "κ: the additive increase while the error keeps its sign",
        },
        ParamSpec {
            name: "phi",
            default: Some(0.2),
            range: Range::Closed(0.0, 1.0),
            doc: "φ: the fraction lost when the error flips",
        },
        ParamSpec {
            name: "theta",
            default: Some(0.7),
            range: Range::Closed(0.0, 1.0),
            doc: "θ: the weight of the past in the error trace δ̄",
        },
    ],
};

/// An entry's rate b and error trace δ̄.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DbdEntry {
    /// The learning rate.
    pub b: f64,
    /// The exponential trace of errors.
    pub trace: f64,
}

/// Delta-bar-delta per entry.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DeltaBarDelta {
    /// Initial b.
    pub beta0: f64,
    /// κ.
    pub kappa: f64,
    /// φ.
    pub phi: f64,
    /// θ.
    pub theta: f64,
    /// Each entry's b and δ̄.
    pub entries: Entries<DbdEntry>,
}

impl DeltaBarDelta {
    /// Builds it from its config.
    pub fn build(
        config: &LearningRateConfig,
    ) -> Result<Box<dyn LearningRatePolicy>, InvalidConfig> {
        let p = Params::read(&INFO, config)?;
        Ok(Box::new(Self {
            beta0: p.get("beta0")?,
            kappa: p.get("kappa")?,
            phi: p.get("phi")?,
            theta: p.get("theta")?,
            entries: Entries::default(),
        }))
    }
}

impl LearningRatePolicy for DeltaBarDelta {
    fn name(&self) -> &str {
        INFO.name
    }

    fn rate(&mut self, ctx: &UpdateContext<'_>) -> Result<Rate, PolicyFailure> {
        let b0 = self.beta0;
        let e = self
            .entries
            .get_or(ctx.entry, || DbdEntry { b: b0, trace: 0.0 });
        let beta = e.b;
        let delta = ctx.delta * ctx.x;
        let agreement = delta * e.trace;
        if agreement > 0.0 {
            e.b = (e.b + self.kappa).min(1.0);
        } else if agreement < 0.0 {
            e.b *= 1.0 - self.phi;
        }
        e.trace = (1.0 - self.theta) * delta + self.theta * e.trace;
        Ok(Rate::with_fsm_memory(beta, ctx))
    }

    super::serde_state!();
}

#[cfg(test)]
mod tests {
    use super::super::testing::*;

    #[test]
    fn beta_grows_with_agreement_and_shrinks_on_flips() {
        let mut p = build("delta_bar_delta", None, &[]);
        // δ̄: 0 → 0.6 → 0.72 → 0.204 → 0.1428. b: 0.5, 0.5 (δ̄ = 0), 0.55 (agree), 0.44 (flip),
        // 0.44 (δ = 0).
        let got = betas(
            p.as_mut(),
            &[(0, 2.0), (0, 1.0), (1, 5.0), (0, -1.0), (0, 0.0), (0, 3.0)],
        );
        assert_close(&got, &[0.5, 0.5, 0.5, 0.55, 0.44, 0.44]);
        let mut p = build("delta_bar_delta", None, &[("beta0", 0.98), ("theta", 0.0)]);
        // θ = 0: δ̄ is the last δ; agreement lifts b to min(1, 1.03).
        assert_close(
            &betas(p.as_mut(), &[(0, 1.0), (0, 1.0), (0, 1.0)]),
            &[0.98, 0.98, 1.0],
        );
    }

    #[test]
    fn the_gradient_is_the_error_times_the_input() {
        // θ = 0, so δ̄ is the last g = δ·x. δ = 1 with x = 1, then δ = 1 with x = −1: g = −1
        // disagrees with δ̄ = 1 and b shrinks by φ, where the error alone kept its sign.
        let mut p = build("delta_bar_delta", None, &[("theta", 0.0)]);
        let mut c = ctx(0, 1.0, 0);
        assert_eq!(p.rate(&c).unwrap().beta, 0.5);
        c.x = -1.0;
        assert_eq!(p.rate(&c).unwrap().beta, 0.5);
        assert_eq!(p.rate(&c).unwrap().beta, 0.4);
    }
}
