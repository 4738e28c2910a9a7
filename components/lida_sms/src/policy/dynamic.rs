//! `dynamic`: the paper's learning rate from a memory of errors, eq. (2) and (3):
//! β = 1/(1 + e^(−θt)), t = n − 2s, where n counts the errors and s the switches of their sign
//! (*Modeling Sensorimotor Learning in LIDA Using a Dynamic Learning Rate*, section 3, after
//! Herzfeld et al. 2014). Generalized by a scope (one memory per FSM, the paper's, or per
//! entry), a decay λ of the memory, a tolerance below which an error is no error, and
//! `debiased`: a switch is counted on δ minus the scope's running mean error (the mean of the
//! errors counted before, decayed by λ as n is), so that a steady bias of the errors no longer
//! reads as persistence. The defaults are the paper's rule.

use super::{
    Entries, LearningRatePolicy, ParamSpec, Params, PolicyFailure, PolicyInfo, Range, Rate,
    UpdateContext,
};
use lida_core::InvalidConfig;
use lida_core::config::{LearningRateConfig, Scope};
use serde::{Deserialize, Serialize};

/// The description of `dynamic`.
pub const INFO: PolicyInfo = PolicyInfo {
    name: "dynamic",
    rule: "β = 1/(1 + e^(−θt)), t = n − 2s; on each error with |δ| > tolerance: \
           n ← λn + 1, s ← λs + [sign switched]; debiased = 1: the sign is that of δ − m, \
           m the scope's running (λ-decayed) mean of the errors counted before",
    source: "Modeling Sensorimotor Learning in LIDA Using a Dynamic Learning Rate, section 3, \
             eq. (2)-(3) (memory of errors after Herzfeld et al. 2014)",
    scoped: true,
    params: &[
        ParamSpec {
            name: "theta",
            default: Some(1.0),
            range: Range::Any,
            doc: "θ: how strongly the stability t moves β",
        },
        ParamSpec {
            name: "decay",
            default: Some(1.0),
            range: Range::LeftOpen(0.0, 1.0),
            doc: "λ: the memory's decay per counted error (1: none, the paper's)",
        },
        ParamSpec {
            name: "tolerance",
            default: Some(0.0),
            range: Range::AtLeast(0.0),
            doc: "an error with |δ| ≤ tolerance is no error (0: only δ = 0, the paper's)",
        },
        ParamSpec {
            name: "debiased",
            default: Some(0.0),
            range: Range::Integer(0, 1),
            doc: "1 (or true): count a switch on δ minus the running mean error (0: the paper's)",
        },
    ],
};

/// A memory of errors with decay: n errors and s sign switches, both decayed by λ per error.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ScopedMemory {
    /// (Decayed) number of errors.
    pub n: f64,
    /// (Decayed) number of sign switches between consecutive errors.
    pub s: f64,
    /// Sign of the last counted error (`true`: positive), `None` before the first.
    pub last_positive: Option<bool>,
    /// (Decayed) sum of the counted errors, kept by a debiased memory only: the running mean
    /// is `sum / n`.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub sum: f64,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

fn is_false(x: &bool) -> bool {
    !*x
}

impl ScopedMemory {
    /// Counts `delta` unless |δ| ≤ `tolerance` (or δ is NaN): n ← λn + 1, s ← λs + switched.
    #[inline]
    pub fn record(&mut self, delta: f64, decay: f64, tolerance: f64) {
        if delta.is_nan() || delta.abs() <= tolerance {
            return;
        }
        let positive = delta > 0.0;
        let switched = self.last_positive.is_some_and(|last| last != positive);
        self.n = decay * self.n + 1.0;
        self.s = decay * self.s + if switched { 1.0 } else { 0.0 };
        self.last_positive = Some(positive);
    }

    /// [`Self::record`] with the sign of δ − m, m = `sum / n` the running mean of the errors
    /// counted before (0 before the first); then the sum takes δ.
    #[inline]
    pub fn record_debiased(&mut self, delta: f64, decay: f64, tolerance: f64) {
        if delta.is_nan() || delta.abs() <= tolerance {
            return;
        }
        let mean = if self.n > 0.0 { self.sum / self.n } else { 0.0 };
        let centred = delta - mean;
        let positive = centred > 0.0;
        let switched = self.last_positive.is_some_and(|last| last != positive);
        self.n = decay * self.n + 1.0;
        self.s = decay * self.s + if switched { 1.0 } else { 0.0 };
        self.sum = decay * self.sum + delta;
        self.last_positive = Some(positive);
    }
}

/// The paper's dynamic learning rate, with its scope, decay and tolerance.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Dynamic {
    /// θ.
    pub theta: f64,
    /// λ.
    pub decay: f64,
    /// Errors with |δ| at most this are no errors.
    pub tolerance: f64,
    /// Whether a switch is counted on δ minus the running mean error.
    #[serde(default, skip_serializing_if = "is_false")]
    pub debiased: bool,
    /// One memory per FSM or per entry.
    pub scope: Scope,
    /// The FSM's memory (scope `fsm`).
    pub memory: ScopedMemory,
    /// The entries' memories (scope `entry`).
    pub entries: Entries<ScopedMemory>,
}

impl Dynamic {
    /// Builds it from its config.
    pub fn build(
        config: &LearningRateConfig,
    ) -> Result<Box<dyn LearningRatePolicy>, InvalidConfig> {
        let p = Params::read(&INFO, config)?;
        Ok(Box::new(Self {
            theta: p.get("theta")?,
            decay: p.get("decay")?,
            tolerance: p.get("tolerance")?,
            debiased: p.get("debiased")? == 1.0,
            scope: p.scope(),
            memory: ScopedMemory::default(),
            entries: Entries::default(),
        }))
    }
}

impl LearningRatePolicy for Dynamic {
    fn name(&self) -> &str {
        INFO.name
    }

    fn rate(&mut self, ctx: &UpdateContext<'_>) -> Result<Rate, PolicyFailure> {
        let memory = match self.scope {
            Scope::Fsm => &mut self.memory,
            Scope::Entry => self.entries.get_or(ctx.entry, ScopedMemory::default),
        };
        let t = memory.n - 2.0 * memory.s;
        let rate = Rate {
            beta: 1.0 / (1.0 + (-t * self.theta).exp()),
            n: memory.n,
            s: memory.s,
        };
        if self.debiased {
            memory.record_debiased(ctx.delta, self.decay, self.tolerance);
        } else {
            memory.record(ctx.delta, self.decay, self.tolerance);
        }
        Ok(rate)
    }

    super::serde_state!();
}

#[cfg(test)]
mod tests {
    use super::super::testing::*;
    use lida_core::config::Scope;

    fn sigmoid(t: f64) -> f64 {
        1.0 / (1.0 + (-t).exp())
    }

    const ERRORS: [(u64, f64); 6] = [(0, 1.0), (0, 0.5), (1, 0.0), (1, -2.0), (0, 3.0), (0, 0.05)];

    #[test]
    fn defaults_are_the_papers_rule() {
        let mut p = build("dynamic", None, &[]);
        // (n, s) before each: (0,0) (1,0) (2,0) (2,0) (3,1) (4,2): t = 0 1 2 2 1 0
        let want = [0.0, 1.0, 2.0, 2.0, 1.0, 0.0].map(sigmoid);
        assert_close(&betas(p.as_mut(), &ERRORS), &want);
        assert_eq!(sigmoid(1.0), 0.731_058_578_630_004_9);
    }

    #[test]
    fn theta_scales_the_stability() {
        let mut p = build("dynamic", None, &[("theta", 0.5)]);
        let want = [0.0, 0.5, 1.0, 1.0, 0.5, 0.0].map(sigmoid);
        assert_close(&betas(p.as_mut(), &ERRORS), &want);
    }

    #[test]
    fn entry_scope_keeps_one_memory_per_entry() {
        let mut p = build("dynamic", Some(Scope::Entry), &[]);
        // entry 0: errors 1, 0.5, 3, 0.05 (no switch): n before = 0 1 2 3
        // entry 1: errors 0 (none), -2: n before = 0 0
        let want = [0.0, 1.0, 0.0, 0.0, 2.0, 3.0].map(sigmoid);
        assert_close(&betas(p.as_mut(), &ERRORS), &want);
    }

    #[test]
    fn decay_and_tolerance_shape_the_memory() {
        let mut p = build("dynamic", None, &[("decay", 0.5), ("tolerance", 0.5)]);
        // counted: 1 (n 1, s 0), 0.5 no, 0 no, -2 (n 1.5, s 1), 3 (n 1.75, s 1.5), 0.05 no
        // before each: (0,0) (1,0) (1,0) (1,0) (1.5,1) (1.75,1.5)
        let want = [0.0, 1.0, 1.0, 1.0, -0.5, -1.25].map(sigmoid);
        assert_close(&betas(p.as_mut(), &ERRORS), &want);
    }

    #[test]
    fn debiased_counts_switches_around_the_running_mean() {
        // Errors 1, 3, 1, 3 (one sign, biased): the paper's rule counts no switch, t = 0 1 2 3.
        // Debiased (m before: 0, 1, 2, 5/3): δ − m = 1, 2, −1, 4/3: signs + + − +, so
        // (n, s) before each = (0,0) (1,0) (2,0) (3,1): t = 0 1 2 1.
        let errors = [(0, 1.0), (0, 3.0), (0, 1.0), (0, 3.0)];
        let mut paper = build("dynamic", None, &[]);
        assert_close(
            &betas(paper.as_mut(), &errors),
            &[0.0, 1.0, 2.0, 3.0].map(sigmoid),
        );
        let mut p = build("dynamic", None, &[("debiased", 1.0)]);
        assert_close(
            &betas(p.as_mut(), &errors),
            &[0.0, 1.0, 2.0, 1.0].map(sigmoid),
        );
        // Per entry, each entry has its own mean: entry 1's first error is centred on 0.
        let mixed = [(0, 1.0), (1, -5.0), (0, 3.0), (1, -4.0), (0, 1.0)];
        let mut e = build("dynamic", Some(Scope::Entry), &[("debiased", 1.0)]);
        // entry 0: 1 (+), 3 − 1 = 2 (+), 1 − 2 = −1 (−): before = (0,0) (1,0) (2,0);
        // entry 1: −5 (−), −4 + 5 = 1 (+): before = (0,0) (1,0).
        assert_close(
            &betas(e.as_mut(), &mixed),
            &[0.0, 0.0, 1.0, 1.0, 2.0].map(sigmoid),
        );
        // Default off: the snapshot carries no new field, so checkpoints are unchanged.
        let snap = build("dynamic", None, &[]).snapshot().unwrap().to_string();
        assert!(
            !snap.contains("debiased") && !snap.contains("sum"),
            "{snap}"
        );
    }
}
