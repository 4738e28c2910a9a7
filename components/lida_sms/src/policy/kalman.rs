//! `kalman`: a scalar Kalman filter per entry, whose gain is the learning rate (Geist &
//! Pietquin, *Kalman Temporal Differences*, JAIR 39, 2010; here with one-hot features, so one
//! variance P per entry): P′ = P + q, β = P′/(P′ + r), P ← (1 − β)·P′. A weight with input x
//! (a linear learner; x = 1 in the tabular SMS) has the diagonal filter of that weight alone:
//! β = min(1, P′/(x²P′ + r)), P ← (1 − β·x²)·P′, so that w ← w + β·δ·x is the Kalman step
//! (the cap, for |x| < 1, keeps β a rate in [0, 1]; with x = 1 it never binds).

use super::{
    Entries, LearningRatePolicy, ParamSpec, Params, PolicyFailure, PolicyInfo, Range, Rate,
    UpdateContext,
};
use lida_core::InvalidConfig;
use lida_core::config::LearningRateConfig;
use serde::{Deserialize, Serialize};

/// The description of `kalman`.
pub const INFO: PolicyInfo = PolicyInfo {
    name: "kalman",
    rule: "per entry: P′ = P + q, β = min(1, P′/(x²·P′ + r)), P ← (1 − β·x²)·P′ (x = 1 in the \
           tabular SMS); P starts at p0",
    source: "Geist & Pietquin, Kalman Temporal Differences, JAIR 39 (2010)",
    scoped: false,
    params: &[
        ParamSpec {
            name: "q",
            default: Some(0.01),
            range: Range::AtLeast(0.0),
            doc: "process noise: how fast an entry's true value is believed to drift",
        },
        ParamSpec {
            name: "r",
            default: Some(1.0),
            range: Range::Above(0.0),
            doc: "observation noise of a reward target",
        },
        ParamSpec {
            name: "p0",
            default: Some(1.0),
            range: Range::AtLeast(0.0),
            doc: "an entry's initial variance",
        },
    ],
};

/// A scalar Kalman filter per entry.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Kalman {
    /// Process noise.
    pub q: f64,
    /// Observation noise.
    pub r: f64,
    /// Initial variance.
    pub p0: f64,
    /// Each entry's variance P.
    pub variance: Entries<f64>,
}

impl Kalman {
    /// Builds it from its config.
    pub fn build(
        config: &LearningRateConfig,
    ) -> Result<Box<dyn LearningRatePolicy>, InvalidConfig> {
        let p = Params::read(&INFO, config)?;
        Ok(Box::new(Self {
            q: p.get("q")?,
            r: p.get("r")?,
            p0: p.get("p0")?,
            variance: Entries::default(),
        }))
    }
}

impl LearningRatePolicy for Kalman {
    fn name(&self) -> &str {
        INFO.name
    }

    fn rate(&mut self, ctx: &UpdateContext<'_>) -> Result<Rate, PolicyFailure> {
        let p0 = self.p0;
        let p = self.variance.get_or(ctx.entry, || p0);
        let predicted = *p + self.q;
        let xx = ctx.x * ctx.x;
        let beta = (predicted / (xx * predicted + self.r)).min(1.0);
        *p = (1.0 - beta * xx) * predicted;
        Ok(Rate::with_fsm_memory(beta, ctx))
    }

    super::serde_state!();
}

#[cfg(test)]
mod tests {
    use super::super::testing::*;

    #[test]
    fn the_gain_shrinks_per_entry() {
        let mut p = build("kalman", None, &[]);
        // entry 0: P′ = 1.01, β = 101/201, P = 101/201; P′ = 10301/20100, β = 10301/30401.
        let got = betas(p.as_mut(), &[(0, 1.0), (1, -5.0), (0, 0.0)]);
        assert_close(&got, &[101.0 / 201.0, 101.0 / 201.0, 10301.0 / 30401.0]);
        let mut p = build("kalman", None, &[("q", 0.5), ("r", 0.5), ("p0", 2.0)]);
        // P′ = 2.5, β = 5/6, P = 5/12; P′ = 11/12, β = 11/17.
        assert_close(
            &betas(p.as_mut(), &[(3, 1.0), (3, 1.0)]),
            &[5.0 / 6.0, 11.0 / 17.0],
        );
    }

    #[test]
    fn an_input_gives_the_diagonal_filter_of_its_weight() {
        // x = 2, defaults: P′ = 1.01, β = 1.01/(4·1.01 + 1) = 101/504, P = (1 − 4β)·1.01.
        let mut p = build("kalman", None, &[]);
        let mut c = ctx(0, 1.0, 0);
        c.x = 2.0;
        let b1 = 101.0 / 504.0;
        let p1 = (1.0 - 4.0 * b1) * 1.01;
        let b2 = (p1 + 0.01) / (4.0 * (p1 + 0.01) + 1.0);
        let got = [p.rate(&c).unwrap().beta, p.rate(&c).unwrap().beta];
        assert!(
            (got[0] - b1).abs() < 1e-15 && (got[1] - b2).abs() < 1e-15,
            "{got:?}"
        );
        // x = 0.1 and P′ > r: the gain P′/(0.01·P′ + r) passes 1 and is capped.
        let mut p = build("kalman", None, &[("p0", 5.0)]);
        c.x = 0.1;
        assert_eq!(p.rate(&c).unwrap().beta, 1.0);
    }
}
