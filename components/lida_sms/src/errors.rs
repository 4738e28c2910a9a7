//! The errors database of one FSM: how many reward errors it has seen and how often their sign
//! switched (section 3 of the paper).

use serde::{Deserialize, Serialize};

/// Memory of reward errors: `n` errors, `s` switches between positive and negative.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ErrorMemory {
    /// Number of errors experienced.
    pub n: u64,
    /// Number of sign switches between consecutive errors.
    pub s: u64,
    /// Sign of the last error (`true`: positive), `None` before the first.
    pub last_positive: Option<bool>,
}

impl ErrorMemory {
    /// Adds an error `delta` (new reward minus stored reward). An error of exactly 0 is no error
    /// and leaves the memory as it is.
    pub fn record(&mut self, delta: f64) {
        if delta == 0.0 || delta.is_nan() {
            return;
        }
        let positive = delta > 0.0;
        if let Some(last) = self.last_positive
            && last != positive
        {
            self.s += 1;
        }
        self.n += 1;
        self.last_positive = Some(positive);
    }

    /// The stability variable of eq. (2): t = n − 2s.
    pub fn t(&self) -> f64 {
        self.n as f64 - 2.0 * self.s as f64
    }
}

/// What the SMS remembers of one Q entry (state, command) for its learning-rate policy.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct EntryHistory {
    /// The entry's own errors.
    pub errors: ErrorMemory,
    /// Its updates so far.
    pub visits: u64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_errors_and_switches_and_ignores_zero() {
        let mut m = ErrorMemory::default();
        for d in [1.0, 0.5, 0.0, -2.0, 3.0, 3.0, 0.0] {
            m.record(d);
        }
        assert_eq!((m.n, m.s), (5, 2));
        assert_eq!(m.t(), 1.0);
        assert_eq!(m.last_positive, Some(true));
    }
}
