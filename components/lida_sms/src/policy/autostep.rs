//! `autostep`: IDBD's meta-gradient step size, normalised so that it needs no tuning of its
//! meta rate to the scale of the errors, and bounded so that a step never overshoots (Mahmood,
//! Sutton, Degris & Pilarski, *Tuning-free step-size adaptation*, ICASSP 2012, Table 1). Per
//! entry, with x the weight's input (1 in the tabular SMS) and g = δ·x·h:
//! v ← max(|g|, v + (1/τ)·α·x²·(|g| − v)); if v > 0: α ← α·e^(μ·g/v);
//! α ← min(1, α / max(α·x², 1)); β = α; then h ← h·(1 − α·x²) + α·δ·x.
//!
//! The paper normalises by M = max(Σⱼ αⱼ·xⱼ², 1) over all the inputs of the example. An
//! instance sees one weight, so M here is that weight's own term, max(α·x², 1): exactly the
//! paper's M with one-hot features (the tabular SMS, where one feature is active), and a
//! weaker bound where many inputs are active at once (each weight alone cannot overshoot; all
//! together can). The cap at 1 keeps β a rate in [0, 1] when |x| < 1; with x = 1 it is M.

use super::{
    Entries, LearningRatePolicy, ParamSpec, Params, PolicyFailure, PolicyInfo, Range, Rate,
    UpdateContext,
};
use lida_core::InvalidConfig;
use lida_core::config::LearningRateConfig;
use serde::{Deserialize, Serialize};

/// The description of `autostep`.
pub const INFO: PolicyInfo = PolicyInfo {
    name: "autostep",
    rule: "per entry, g = δ·x·h (x = 1 in the tabular SMS): v ← max(|g|, v + α·x²·(|g| − v)/tau); \
           if v > 0: α ← α·e^(mu·g/v); α ← min(1, α/max(α·x², 1)); β = α; \
           then h ← h·(1 − α·x²) + α·δ·x; α starts at alpha0, h and v at 0",
    source: "Mahmood, Sutton, Degris & Pilarski, Tuning-free step-size adaptation, ICASSP (2012), \
             Table 1 (M over the one weight: exact for one-hot features)",
    scoped: false,
    params: &[
        ParamSpec {
            name: "alpha0",
            default: Some(0.5),
            range: Range::LeftOpen(0.0, 1.0),
            doc: "an entry's initial step size α",
        },
        ParamSpec {
            name: "mu",
            default: Some(0.01),
            range: Range::AtLeast(0.0),
            doc: "μ: the meta step size",
        },
        ParamSpec {
            name: "tau",
            default: Some(10_000.0),
            range: Range::Above(0.0),
            doc: "τ: the time scale of v, the running bound on |δ·x·h|",
        },
    ],
};

/// An entry's step size α, trace h and normaliser v.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AutostepEntry {
    /// α.
    pub alpha: f64,
    /// h: the decaying trace of recent updates.
    pub h: f64,
    /// v: the running bound on |δ·x·h|.
    pub v: f64,
}

/// Autostep per entry.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Autostep {
    /// Initial α.
    pub alpha0: f64,
    /// μ.
    pub mu: f64,
    /// τ.
    pub tau: f64,
    /// Each entry's α, h and v.
    pub entries: Entries<AutostepEntry>,
}

impl Autostep {
    /// Builds it from its config.
    pub fn build(
        config: &LearningRateConfig,
    ) -> Result<Box<dyn LearningRatePolicy>, InvalidConfig> {
        let p = Params::read(&INFO, config)?;
        Ok(Box::new(Self {
            alpha0: p.get("alpha0")?,
            mu: p.get("mu")?,
            tau: p.get("tau")?,
            entries: Entries::default(),
        }))
    }
}

impl LearningRatePolicy for Autostep {
    fn name(&self) -> &str {
        INFO.name
    }

    fn rate(&mut self, ctx: &UpdateContext<'_>) -> Result<Rate, PolicyFailure> {
        let alpha0 = self.alpha0;
        let e = self.entries.get_or(ctx.entry, || AutostepEntry {
            alpha: alpha0,
            h: 0.0,
            v: 0.0,
        });
        let (delta, x) = (ctx.delta, ctx.x);
        let xx = x * x;
        let g = delta * x * e.h;
        e.v = g.abs().max(e.v + e.alpha * xx * (g.abs() - e.v) / self.tau);
        if e.v > 0.0 {
            e.alpha *= (self.mu * g / e.v).exp();
        }
        e.alpha = (e.alpha / (e.alpha * xx).max(1.0)).min(1.0);
        let beta = e.alpha;
        e.h = e.h * (1.0 - beta * xx) + beta * delta * x;
        Ok(Rate::with_fsm_memory(beta, ctx))
    }

    super::serde_state!();
}

#[cfg(test)]
mod tests {
    use super::super::testing::*;

    #[test]
    fn the_step_size_follows_the_normalised_correlation_of_errors() {
        let mut p = build(
            "autostep",
            None,
            &[("alpha0", 0.1), ("mu", 0.5), ("tau", 10.0)],
        );
        // δ = 1: h = 0, g = 0, v = max(0, 0) = 0, α = 0.1, h = 0.1.
        // δ = 2: g = 0.2, v = max(0.2, 0 + 0.1·0.2/10) = 0.2, α = 0.1·e^(0.5), h = 0.1(1 − α) + 2α.
        // δ = −1: g = −h, v = max(h, 0.2 + α·(h − 0.2)/10), α ← α·e^(−0.5·h/v).
        let a2 = 0.1 * 0.5_f64.exp();
        let h2 = 0.1 * (1.0 - a2) + 2.0 * a2;
        let v3 = h2.max(0.2 + a2 * (h2 - 0.2) / 10.0);
        let a3 = a2 * (-0.5 * h2 / v3).exp();
        let got = betas(p.as_mut(), &[(0, 1.0), (1, 5.0), (0, 2.0), (0, -1.0)]);
        assert_close(&got, &[0.1, 0.1, a2, a3]);
    }

    #[test]
    fn a_step_never_overshoots() {
        // μ = 10 drives α up: e^(10·g/v) with g = v is e^10, and M = max(α, 1) brings it to 1.
        let mut p = build("autostep", None, &[("mu", 10.0)]);
        let got = betas(p.as_mut(), &[(0, 1.0), (0, 1.0), (0, 1.0)]);
        assert_close(&got, &[0.5, 1.0, 1.0]);
        // x = 2 with α = 0.5: α·x² = 2, so α = 0.5/2 = 0.25 and the step is α·x² = 1.
        let mut p = build("autostep", None, &[]);
        let mut c = ctx(0, 1.0, 0);
        c.x = 2.0;
        assert_eq!(p.rate(&c).unwrap().beta, 0.25);
    }
}
