//! Durations in fixed buckets, in seconds, as Prometheus histograms keep them: the same bucket
//! bounds everywhere (nodes, launcher, recordings), so histograms add and subtract bucket by
//! bucket, and quantiles come from the buckets.

use serde::{Deserialize, Serialize};

/// The upper bounds of the buckets, in seconds: 1, 1.5, 2, 3, 4, 5 and 7 of each decade from
/// 1 µs to 7 s, and 10 s; a last bucket (`+Inf`) holds the rest. Neighbouring bounds are at
/// most 1.5 apart, so an interpolated quantile is within that factor of the true one.
pub const BOUNDS_S: [f64; 50] = [
    1e-6, 1.5e-6, 2e-6, 3e-6, 4e-6, 5e-6, 7e-6, //
    1e-5, 1.5e-5, 2e-5, 3e-5, 4e-5, 5e-5, 7e-5, //
    1e-4, 1.5e-4, 2e-4, 3e-4, 4e-4, 5e-4, 7e-4, //
    1e-3, 1.5e-3, 2e-3, 3e-3, 4e-3, 5e-3, 7e-3, //
    1e-2, 1.5e-2, 2e-2, 3e-2, 4e-2, 5e-2, 7e-2, //
    1e-1, 1.5e-1, 2e-1, 3e-1, 4e-1, 5e-1, 7e-1, //
    1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 7.0, //
    10.0,
];

/// How many buckets a histogram has: one per bound, and `+Inf`.
pub const BUCKETS: usize = BOUNDS_S.len() + 1;

/// Observed durations: a count per bucket (not cumulative), their sum and their count.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct Histogram {
    /// Observations per bucket, bucket `i` holding those in `(BOUNDS_S[i-1], BOUNDS_S[i]]`;
    /// the last one those above 10 s.
    pub counts: Vec<u64>,
    /// Their sum, in seconds.
    pub sum_s: f64,
    /// How many.
    pub count: u64,
}

impl Default for Histogram {
    fn default() -> Self {
        Self {
            counts: vec![0; BUCKETS],
            sum_s: 0.0,
            count: 0,
        }
    }
}

impl Histogram {
    /// Adds one duration of `seconds`.
    pub fn observe(&mut self, seconds: f64) {
        let bucket = BOUNDS_S.partition_point(|&bound| bound < seconds);
        if let Some(count) = self.counts.get_mut(bucket) {
            *count += 1;
        }
        self.sum_s += seconds;
        self.count += 1;
    }

    /// What was observed since `earlier` (an older copy of this histogram).
    pub fn since(&self, earlier: &Histogram) -> Histogram {
        let counts = self
            .counts
            .iter()
            .zip(earlier.counts.iter().chain(std::iter::repeat(&0)))
            .map(|(now, then)| now.saturating_sub(*then))
            .collect();
        Histogram {
            counts,
            sum_s: (self.sum_s - earlier.sum_s).max(0.0),
            count: self.count.saturating_sub(earlier.count),
        }
    }

    /// The `q` quantile (0 ≤ q ≤ 1), interpolated linearly inside its bucket; `None` with no
    /// observation. Values in the `+Inf` bucket read as its lower bound, 10 s.
    pub fn quantile(&self, q: f64) -> Option<f64> {
        if self.count == 0 {
            return None;
        }
        let rank = q.clamp(0.0, 1.0) * self.count as f64;
        let mut below = 0u64;
        for (bucket, &count) in self.counts.iter().enumerate() {
            if count == 0 {
                continue;
            }
            if (below + count) as f64 >= rank {
                let lower = if bucket == 0 {
                    0.0
                } else {
                    BOUNDS_S[bucket - 1]
                };
                let Some(&upper) = BOUNDS_S.get(bucket) else {
                    return Some(lower);
                };
                let within = ((rank - below as f64) / count as f64).clamp(0.0, 1.0);
                return Some(lower + (upper - lower) * within);
            }
            below += count;
        }
        BOUNDS_S.last().copied()
    }

    /// The mean, in seconds; `None` with no observation.
    pub fn mean(&self) -> Option<f64> {
        (self.count > 0).then(|| self.sum_s / self.count as f64)
    }

    /// (upper bound, cumulative count) of every bucket, `+Inf` last as `f64::INFINITY`: the
    /// Prometheus `_bucket{le=...}` series.
    pub fn cumulative(&self) -> impl Iterator<Item = (f64, u64)> + '_ {
        let bounds = BOUNDS_S.iter().copied().chain([f64::INFINITY]);
        bounds
            .zip(&self.counts)
            .scan(0u64, |total, (bound, &count)| {
                *total += count;
                Some((bound, *total))
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_rise_by_at_most_half() {
        for pair in BOUNDS_S.windows(2) {
            assert!(
                pair[1] > pair[0] && pair[1] / pair[0] <= 1.5 + 1e-9,
                "{pair:?}"
            );
        }
    }

    #[test]
    fn an_observation_goes_into_the_bucket_its_bound_closes() {
        let mut h = Histogram::default();
        h.observe(1e-6);
        h.observe(1.2e-6);
        h.observe(0.004);
        h.observe(60.0);
        assert_eq!(h.counts[0], 1, "a bound is inclusive (le)");
        assert_eq!(h.counts[1], 1);
        assert_eq!(h.counts[BOUNDS_S.partition_point(|&b| b < 0.004)], 1);
        assert_eq!(h.counts[BUCKETS - 1], 1, "above 10 s: +Inf");
        assert_eq!(h.count, 4);
        let last = h.cumulative().last().unwrap();
        assert_eq!(last, (f64::INFINITY, 4));
    }

    #[test]
    fn quantiles_fall_within_the_bucket_of_the_true_value() {
        let mut h = Histogram::default();
        for i in 1..=1000 {
            h.observe(f64::from(i) * 1e-5); // 10 µs .. 10 ms, uniform
        }
        let p50 = h.quantile(0.5).unwrap();
        let p99 = h.quantile(0.99).unwrap();
        assert!((p50 / 5e-3 - 1.0).abs() < 0.5, "p50 {p50}");
        assert!((p99 / 9.9e-3 - 1.0).abs() < 0.5, "p99 {p99}");
        assert!(p50 < p99);
        assert_eq!(Histogram::default().quantile(0.5), None);
    }

    #[test]
    fn since_is_what_came_after() {
        let mut h = Histogram::default();
        h.observe(1e-3);
        let then = h.clone();
        h.observe(2e-3);
        h.observe(2e-3);
        let window = h.since(&then);
        assert_eq!(window.count, 2);
        assert!((window.sum_s - 4e-3).abs() < 1e-12);
        assert_eq!(window.quantile(0.5).map(|q| q > 1.5e-3), Some(true));
    }
}
