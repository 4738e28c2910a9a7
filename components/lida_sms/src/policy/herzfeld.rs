//! `herzfeld`: a memory of errors as binned sensitivities (Herzfeld, Vaswani, Marko &
//! Shadmehr, *A memory of errors in sensorimotor learning*, Science 345, 2014, the idea the
//! paper's dynamic rate is built on). β is the weight of the current error's bin; a weight
//! grows when the error that fell in its bin is followed by one of the same sign, and shrinks
//! when it is followed by one of the other sign.
//!
//! bin(δ) = min(bins − 1, ⌊(clamp(δ, −range, range) + range) / (2·range) · bins⌋);
//! β = w[bin(δ)]; after the update, if δ ≠ 0 and the scope has an earlier non-zero error δp:
//! w[bin(δp)] ← clamp(w[bin(δp)] + σ·sign(δp·δ), 0, 1); then (δ ≠ 0) δp ← δ.

use super::{
    Entries, LearningRatePolicy, ParamSpec, Params, PolicyFailure, PolicyInfo, Range, Rate,
    UpdateContext,
};
use lida_core::InvalidConfig;
use lida_core::config::{LearningRateConfig, Scope};
use serde::{Deserialize, Serialize};

/// The description of `herzfeld`.
pub const INFO: PolicyInfo = PolicyInfo {
    name: "herzfeld",
    rule: "β = w[bin(δ)], bins over [−range, range]; after a non-zero δ following a non-zero δp: \
           w[bin(δp)] ← clamp(w[bin(δp)] + sigma·sign(δp·δ), 0, 1); weights start at beta0",
    source: "Herzfeld, Vaswani, Marko & Shadmehr, A memory of errors in sensorimotor learning, \
             Science 345 (2014)",
    scoped: true,
    params: &[
        ParamSpec {
            name: "beta0",
            default: Some(0.5),
            range: Range::Closed(0.0, 1.0),
            doc: "every bin's initial weight",
        },
        ParamSpec {
            name: "sigma",
            default: Some(0.05),
            range: Range::AtLeast(0.0),
            doc: "σ: a weight's step per consistent or inconsistent pair of errors",
        },
        ParamSpec {
            name: "bins",
            default: Some(10.0),
            range: Range::Integer(1, 1000),
            doc: "number of error bins",
        },
        ParamSpec {
            name: "range",
            default: Some(10.0),
            range: Range::Above(0.0),
            doc: "errors are clamped to [−range, range] before binning",
        },
    ],
};

/// One scope's sensitivities and last non-zero error.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sensitivities {
    /// w per bin.
    pub weights: Vec<f64>,
    /// The last non-zero error, if any.
    pub previous: Option<f64>,
}

/// Herzfeld's memory of errors, one set of weights per FSM or per entry.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Herzfeld {
    /// Initial weight.
    pub beta0: f64,
    /// σ.
    pub sigma: f64,
    /// Number of bins.
    pub bins: usize,
    /// Clamp range of errors.
    pub range: f64,
    /// One memory per FSM or per entry.
    pub scope: Scope,
    /// The FSM's weights (scope `fsm`).
    pub memory: Sensitivities,
    /// The entries' weights (scope `entry`).
    pub entries: Entries<Sensitivities>,
}

impl Herzfeld {
    /// Builds it from its config.
    pub fn build(
        config: &LearningRateConfig,
    ) -> Result<Box<dyn LearningRatePolicy>, InvalidConfig> {
        let p = Params::read(&INFO, config)?;
        let beta0 = p.get("beta0")?;
        let bins = p.get("bins")? as usize;
        Ok(Box::new(Self {
            beta0,
            sigma: p.get("sigma")?,
            bins,
            range: p.get("range")?,
            scope: p.scope(),
            memory: Sensitivities {
                weights: vec![beta0; bins],
                previous: None,
            },
            entries: Entries::default(),
        }))
    }

    fn bin(bins: usize, range: f64, delta: f64) -> usize {
        let x = (delta.clamp(-range, range) + range) / (2.0 * range) * bins as f64;
        (x.floor() as usize).min(bins - 1)
    }
}

impl LearningRatePolicy for Herzfeld {
    fn name(&self) -> &str {
        INFO.name
    }

    fn rate(&mut self, ctx: &UpdateContext<'_>) -> Result<Rate, PolicyFailure> {
        let (bins, range, sigma) = (self.bins, self.range, self.sigma);
        let memory = match self.scope {
            Scope::Fsm => &mut self.memory,
            Scope::Entry => {
                let weights = vec![self.beta0; bins];
                self.entries.get_or(ctx.entry, || Sensitivities {
                    weights,
                    previous: None,
                })
            }
        };
        let delta = ctx.delta;
        let beta = memory.weights[Self::bin(bins, range, delta)];
        if delta != 0.0 {
            if let Some(previous) = memory.previous {
                // sign(δp·δ) from the signs, so that no underflow of the product can flip it.
                let sign = if (previous > 0.0) == (delta > 0.0) {
                    1.0
                } else {
                    -1.0
                };
                let w = &mut memory.weights[Self::bin(bins, range, previous)];
                *w = (*w + sigma * sign).clamp(0.0, 1.0);
            }
            memory.previous = Some(delta);
        }
        Ok(Rate::with_fsm_memory(beta, ctx))
    }

    super::serde_state!();
}

#[cfg(test)]
mod tests {
    use super::super::testing::*;
    use super::Herzfeld;
    use lida_core::config::Scope;

    #[test]
    fn bins_cover_the_clamped_range() {
        let bin = |d| Herzfeld::bin(10, 10.0, d);
        assert_eq!([bin(2.0), bin(3.0), bin(-1.0), bin(0.0)], [6, 6, 4, 5]);
        assert_eq!([bin(10.0), bin(50.0), bin(-10.0), bin(-50.0)], [9, 9, 0, 0]);
        assert_eq!(Herzfeld::bin(1, 10.0, 3.0), 0);
    }

    #[test]
    fn weights_learn_from_consecutive_errors() {
        let mut p = build("herzfeld", None, &[]);
        // bins: 2 → 6, 3 → 6, −1 → 4, 0 → 5, 2.5 → 6.
        // w6: 0.5 → 0.55 (2 then 3) → 0.6 (3 then 2) → 0.55 (2 then −1); 0 changes nothing;
        // w4: 0.5 → 0.45 (−1 then 2.5).
        let errors = [2.0, 3.0, 2.0, -1.0, 0.0, 2.5, -1.0].map(|d| (0, d));
        assert_close(
            &betas(p.as_mut(), &errors),
            &[0.5, 0.5, 0.55, 0.5, 0.5, 0.55, 0.45],
        );
        let mut p = build(
            "herzfeld",
            None,
            &[("beta0", 1.0), ("sigma", 0.5), ("bins", 1.0)],
        );
        assert_close(
            &betas(p.as_mut(), &[(0, 1.0), (0, 1.0), (0, -1.0), (0, 1.0)]),
            &[1.0, 1.0, 1.0, 0.5],
        );
    }

    #[test]
    fn entry_scope_keeps_weights_per_entry() {
        let mut p = build("herzfeld", Some(Scope::Entry), &[]);
        // entry 0: 2 then 3 lifts its w6; entry 1's first error sees fresh weights.
        let got = betas(
            p.as_mut(),
            &[(0, 2.0), (0, 3.0), (1, 2.0), (0, 2.0), (1, 2.0)],
        );
        assert_close(&got, &[0.5, 0.5, 0.5, 0.55, 0.5]);
    }
}
