//! `autostep`: IDBD's meta-gradient step size, normalised so that it needs no tuning of its
//! meta rate to the scale of the errors, and bounded so that a step never overshoots (Mahmood,
//! Sutton, Degris & Pilarski, *Tuning-free step-size adaptation*, ICASSP 2012, Table 1). For
//! one example with inputs x (x = 1 for the one active feature of the tabular SMS), per weight
//! i with gᵢ = δ·xᵢ·hᵢ: vᵢ ← max(|gᵢ|, vᵢ + (1/τ)·αᵢ·xᵢ²·(|gᵢ| − vᵢ)); if vᵢ > 0:
//! αᵢ ← αᵢ·e^(μ·gᵢ/vᵢ); then **one** normaliser for the example, M = max(Σⱼ αⱼ·xⱼ², 1), and
//! αᵢ ← αᵢ/M for every i; βᵢ = αᵢ; hᵢ ← hᵢ·(1 − αᵢ·xᵢ²) + αᵢ·δ·xᵢ.
//!
//! A linear learner asks for a whole example at once ([`LearningRatePolicy::rate_example`]);
//! the SMS asks for one entry at a time, the one active feature, where M is that entry's own
//! term. β is capped at 1 (the SMS's range of β); with x = 1 the cap never binds (M ≥ α).
//!
//! `autostep_per_weight` is this project's earlier variant: each weight normalised by its own
//! term, M = max(αᵢ·xᵢ², 1). The same as the paper's with one-hot inputs; a weaker bound where
//! many inputs are active at once (each weight alone cannot overshoot, all together can).

use super::{
    Entries, EntryKey, LearningRatePolicy, ParamSpec, Params, PolicyFailure, PolicyInfo, Range,
    Rate, UpdateContext,
};
use lida_core::InvalidConfig;
use lida_core::config::LearningRateConfig;
use serde::{Deserialize, Serialize};

const PARAMS: &[ParamSpec] = &[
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
];

/// The description of `autostep` (Mahmood et al.'s, the normaliser summed over the example).
pub const INFO: PolicyInfo = PolicyInfo {
    name: "autostep",
    rule: "per weight i of an example, gᵢ = δ·xᵢ·hᵢ (x = 1 in the tabular SMS): \
           vᵢ ← max(|gᵢ|, vᵢ + αᵢ·xᵢ²·(|gᵢ| − vᵢ)/tau); if vᵢ > 0: αᵢ ← αᵢ·e^(mu·gᵢ/vᵢ); \
           M = max(Σⱼ αⱼ·xⱼ², 1); αᵢ ← min(1, αᵢ/M); β = α; \
           then hᵢ ← hᵢ·(1 − αᵢ·xᵢ²) + αᵢ·δ·xᵢ; α starts at alpha0, h and v at 0",
    source: "Mahmood, Sutton, Degris & Pilarski, Tuning-free step-size adaptation, ICASSP (2012), \
             Table 1, as published (one normaliser M summed over the example's inputs)",
    scoped: false,
    params: PARAMS,
};

/// The description of `autostep_per_weight` (this project's variant).
pub const INFO_PER_WEIGHT: PolicyInfo = PolicyInfo {
    name: "autostep_per_weight",
    rule: "autostep with each weight normalised by its own term, M = max(αᵢ·xᵢ², 1), instead of \
           the sum over the example (the same with one-hot inputs, as in the SMS)",
    source: "this project's variant of Mahmood, Sutton, Degris & Pilarski (2012) Table 1; \
             not the published algorithm where several inputs are active",
    scoped: false,
    params: PARAMS,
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

/// Autostep per entry (a weight of a linear learner, a Q entry of the SMS).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Autostep {
    /// Initial α.
    pub alpha0: f64,
    /// μ.
    pub mu: f64,
    /// τ.
    pub tau: f64,
    /// `true`: this project's variant, each weight normalised alone (`autostep_per_weight`).
    #[serde(default)]
    pub per_weight: bool,
    /// Each entry's α, h and v.
    pub entries: Entries<AutostepEntry>,
}

impl Autostep {
    /// Builds Mahmood et al.'s from its config.
    pub fn build(
        config: &LearningRateConfig,
    ) -> Result<Box<dyn LearningRatePolicy>, InvalidConfig> {
        Self::build_as(&INFO, config, false).map(|p| Box::new(p) as _)
    }

    /// Builds the per-weight variant from its config.
    pub fn build_per_weight(
        config: &LearningRateConfig,
    ) -> Result<Box<dyn LearningRatePolicy>, InvalidConfig> {
        Self::build_as(&INFO_PER_WEIGHT, config, true).map(|p| Box::new(p) as _)
    }

    fn build_as(
        info: &'static PolicyInfo,
        config: &LearningRateConfig,
        per_weight: bool,
    ) -> Result<Self, InvalidConfig> {
        let p = Params::read(info, config)?;
        Ok(Self {
            alpha0: p.get("alpha0")?,
            mu: p.get("mu")?,
            tau: p.get("tau")?,
            per_weight,
            entries: Entries::default(),
        })
    }

    /// The step before normalising: v and α of `entry` moved by the error `delta` on input `x`.
    fn meta_step(&mut self, entry: EntryKey, delta: f64, x: f64) -> f64 {
        let alpha0 = self.alpha0;
        let e = self.entries.get_or(entry, || AutostepEntry {
            alpha: alpha0,
            h: 0.0,
            v: 0.0,
        });
        let xx = x * x;
        let g = delta * x * e.h;
        e.v = g.abs().max(e.v + e.alpha * xx * (g.abs() - e.v) / self.tau);
        if e.v > 0.0 {
            e.alpha *= (self.mu * g / e.v).exp();
        }
        e.alpha * xx
    }

    /// α of `entry` divided by `m` (capped at 1), then its trace moved: β.
    fn normalise(&mut self, entry: EntryKey, m: f64, delta: f64, x: f64) -> f64 {
        let alpha0 = self.alpha0;
        let e = self.entries.get_or(entry, || AutostepEntry {
            alpha: alpha0,
            h: 0.0,
            v: 0.0,
        });
        e.alpha = (e.alpha / m).min(1.0);
        e.h = e.h * (1.0 - e.alpha * x * x) + e.alpha * delta * x;
        e.alpha
    }
}

impl LearningRatePolicy for Autostep {
    fn name(&self) -> &str {
        if self.per_weight {
            INFO_PER_WEIGHT.name
        } else {
            INFO.name
        }
    }

    fn rate(&mut self, ctx: &UpdateContext<'_>) -> Result<Rate, PolicyFailure> {
        let term = self.meta_step(ctx.entry, ctx.delta, ctx.x);
        let beta = self.normalise(ctx.entry, term.max(1.0), ctx.delta, ctx.x);
        Ok(Rate::with_fsm_memory(beta, ctx))
    }

    fn couples_weights(&self) -> bool {
        !self.per_weight
    }

    fn rate_example(&mut self, ctxs: &[UpdateContext<'_>]) -> Result<Vec<Rate>, PolicyFailure> {
        if self.per_weight {
            return ctxs.iter().map(|c| self.rate(c)).collect();
        }
        let terms: Vec<f64> = ctxs
            .iter()
            .map(|c| self.meta_step(c.entry, c.delta, c.x))
            .collect();
        let m = terms.iter().sum::<f64>().max(1.0);
        Ok(ctxs
            .iter()
            .map(|c| Rate::with_fsm_memory(self.normalise(c.entry, m, c.delta, c.x), c))
            .collect())
    }

    super::serde_state!();
}

#[cfg(test)]
#[path = "autostep_tests.rs"]
mod tests;
