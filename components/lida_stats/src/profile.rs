//! Performance profiles (score distributions): for each threshold τ, the fraction of all
//! runs × tasks whose score exceeds τ, with stratified bootstrap confidence bands (Agarwal et
//! al. 2021, section 4.2; rliable `create_performance_profile` with its default
//! `use_score_distribution=True`, i.e. `np.mean(scores > tau)` over the pooled scores).

use crate::bootstrap::{Bootstrap, Interval};
use crate::error::check_finite;
use crate::resample::Ranked;
use crate::{Sample, StatsError};
use serde::{Deserialize, Serialize};

/// One point of a performance profile.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProfilePoint {
    /// The threshold τ.
    pub tau: f64,
    /// The fraction of scores strictly above τ.
    pub fraction: f64,
    /// Its percentile bootstrap confidence interval.
    pub ci: Interval,
}

/// The performance profile of `sample` at each threshold of `taus` (in the order given), with
/// stratified bootstrap confidence intervals (resampling runs within tasks; percentile method).
///
/// Errors: [`StatsError::Empty`] for no thresholds, [`StatsError::NonFiniteValue`] for a NaN
/// or infinite one, [`StatsError::NoResamples`] or [`StatsError::InvalidConfidence`].
pub fn performance_profile(
    sample: &Sample,
    taus: &[f64],
    config: &Bootstrap,
) -> Result<Vec<ProfilePoint>, StatsError> {
    const WHAT: &str = "performance profile thresholds";
    if taus.is_empty() {
        return Err(StatsError::Empty { what: WHAT });
    }
    check_finite(taus, WHAT)?;
    config.validate()?;
    let n = sample.num_scores() as f64;
    let ranked = Ranked::new(sample);
    // Scores at sorted positions cut.. are those above τ.
    let cuts: Vec<usize> = (taus.iter())
        .map(|&tau| ranked.sorted().partition_point(|&s| s <= tau))
        .collect();
    let mut replicates = vec![Vec::with_capacity(config.resamples); taus.len()];
    let (mut draw, mut below) = (ranked.draw(), vec![0; sample.num_scores() + 1]);
    let mut rng = config.rng(0);
    for _ in 0..config.resamples {
        ranked.resample(&mut rng, &mut draw);
        // below[r]: how many drawn scores have a sorted position under r.
        for (r, &c) in draw.counts.iter().enumerate() {
            below[r + 1] = below[r] + c;
        }
        for (values, &cut) in replicates.iter_mut().zip(&cuts) {
            values.push((sample.num_scores() - below[cut]) as f64 / n);
        }
    }
    (taus.iter().zip(&mut replicates))
        .map(|(&tau, values)| {
            let fraction = sample.scores().filter(|&s| s > tau).count() as f64 / n;
            let ci = config.interval(values, "performance profile")?;
            Ok(ProfilePoint { tau, fraction, ci })
        })
        .collect()
}

/// `count` evenly spaced thresholds from `low` to `high` inclusive (numpy `linspace`), for
/// [`performance_profile`].
///
/// Errors: [`StatsError::NonFiniteParameter`] for a NaN or infinite bound,
/// [`StatsError::TooFew`] for fewer than 2 thresholds.
pub fn thresholds(low: f64, high: f64, count: usize) -> Result<Vec<f64>, StatsError> {
    for (name, value) in [("low", low), ("high", high)] {
        if !value.is_finite() {
            return Err(StatsError::NonFiniteParameter { name, value });
        }
    }
    if count < 2 {
        return Err(StatsError::TooFew {
            what: "thresholds",
            needed: 2,
            found: count,
        });
    }
    let step = (high - low) / (count - 1) as f64;
    Ok((0..count)
        .map(|i| {
            if i + 1 == count {
                high
            } else {
                low + step * i as f64
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_computed_fractions() {
        // Pooled scores 0 1 2 2 3 5 (6 scores).
        // τ = 2: above are 3 and 5 → 2/6 (2 itself is not above 2).
        // τ = -1: all six → 1. τ = 5: none → 0. τ = 0.5: 1 2 2 3 5 → 5/6.
        let s = Sample::new(vec![vec![2.0, 0.0, 5.0], vec![3.0, 2.0, 1.0]]).expect("ok");
        let profile =
            performance_profile(&s, &[2.0, -1.0, 5.0, 0.5], &Bootstrap::seeded(2)).expect("valid");
        let fractions: Vec<f64> = profile.iter().map(|p| p.fraction).collect();
        assert_eq!(fractions, vec![2.0 / 6.0, 1.0, 0.0, 5.0 / 6.0]);
        for point in &profile {
            assert!(point.ci.contains(point.fraction), "{point:?}");
        }
        // Every resample keeps all scores above -1 and none above the maximum.
        assert_eq!(
            profile[1].ci,
            Interval {
                low: 1.0,
                high: 1.0
            }
        );
        assert_eq!(
            profile[2].ci,
            Interval {
                low: 0.0,
                high: 0.0
            }
        );
    }

    #[test]
    fn bands_are_monotone_in_tau() {
        let s = Sample::from_runs((0..50).map(|i| f64::from(i * 7 % 13)).collect()).expect("ok");
        let taus = thresholds(-1.0, 13.0, 15).expect("valid");
        let profile = performance_profile(&s, &taus, &Bootstrap::seeded(5)).expect("ok");
        for w in profile.windows(2) {
            assert!(w[1].fraction <= w[0].fraction, "{w:?}");
            assert!(
                w[1].ci.low <= w[0].ci.low && w[1].ci.high <= w[0].ci.high,
                "{w:?}"
            );
        }
    }

    #[test]
    fn thresholds_span_the_bounds() {
        assert_eq!(thresholds(0.0, 1.0, 5), Ok(vec![0.0, 0.25, 0.5, 0.75, 1.0]));
        assert!(matches!(
            thresholds(0.0, 1.0, 1),
            Err(StatsError::TooFew { found: 1, .. })
        ));
        assert!(matches!(
            thresholds(f64::NAN, 1.0, 3),
            Err(StatsError::NonFiniteParameter { name: "low", .. })
        ));
    }

    #[test]
    fn bad_thresholds_are_errors() {
        let s = Sample::from_runs(vec![1.0]).expect("ok");
        let c = Bootstrap::default();
        assert!(matches!(
            performance_profile(&s, &[], &c),
            Err(StatsError::Empty { .. })
        ));
        assert!(matches!(
            performance_profile(&s, &[0.0, f64::NAN], &c),
            Err(StatsError::NonFiniteValue { index: 1, .. })
        ));
    }
}
