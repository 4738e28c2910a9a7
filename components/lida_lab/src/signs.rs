//! The sign measures of a sequence of errors, as docs/findings.md defines them for the lab and
//! the box task alike: P(same sign as the previous error), the lag-1 correlation of
//! consecutive signs, and the drift per update of the paper's stability t = n − 2s. Errors of
//! exactly 0 are no errors (dropped), as in the paper's rule.

/// Accumulates one sequence's pairs of consecutive signs and t.
#[derive(Clone, Debug, Default)]
pub struct SignStats {
    last: Option<f64>,
    updates: u64,
    pairs: f64,
    same: f64,
    sum_a: f64,
    sum_b: f64,
    sum_ab: f64,
}

impl SignStats {
    /// Adds one update's error (0 or NaN: an update, no error).
    pub fn push(&mut self, delta: f64) {
        self.updates += 1;
        if delta == 0.0 || delta.is_nan() {
            return;
        }
        let b = if delta > 0.0 { 1.0 } else { -1.0 };
        if let Some(a) = self.last {
            self.pairs += 1.0;
            self.same += f64::from(u8::from(a == b));
            self.sum_a += a;
            self.sum_b += b;
            self.sum_ab += a * b;
        }
        self.last = Some(b);
    }

    /// P(same): the fraction of consecutive pairs with equal signs (NaN without pairs).
    pub fn p_same(&self) -> f64 {
        self.same / self.pairs
    }

    /// Pearson's r of (sₖ₋₁, sₖ) over the pairs (NaN when either member is constant).
    pub fn lag1(&self) -> f64 {
        let n = self.pairs;
        let (ma, mb) = (self.sum_a / n, self.sum_b / n);
        // a² = b² = 1, so the variances are 1 − mean².
        let cov = self.sum_ab / n - ma * mb;
        let var = (1.0 - ma * ma) * (1.0 - mb * mb);
        if var <= 0.0 {
            f64::NAN
        } else {
            cov / var.sqrt()
        }
    }

    /// t's drift per update: (t at the end − t at the start, 0) / updates, where each error
    /// adds 1 to n and each switch 2 to 2s.
    pub fn t_drift(&self) -> f64 {
        let errors = self.pairs + f64::from(u8::from(self.last.is_some()));
        let switches = self.pairs - self.same;
        (errors - 2.0 * switches) / self.updates as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_computed_sequences() {
        let mut s = SignStats::default();
        for d in [1.0, 2.0, 0.0, -1.0, -3.0, 4.0] {
            s.push(d);
        }
        // signs + + − − +: pairs (+,+) (+,−) (−,−) (−,+): 2 same of 4.
        assert_eq!(s.p_same(), 0.5);
        // a = + + − −, b = + − − +: means 0 and 0, cov = (1 − 1 + 1 − 1)/4 = 0.
        assert_eq!(s.lag1(), 0.0);
        // n = 5, s = 2, t = 1 over 6 updates.
        assert_eq!(s.t_drift(), 1.0 / 6.0);
        let mut s = SignStats::default();
        for d in [1.0, 1.0, 1.0] {
            s.push(d);
        }
        assert_eq!((s.p_same(), s.t_drift()), (1.0, 1.0));
        assert!(s.lag1().is_nan(), "constant signs have no correlation");
    }
}
