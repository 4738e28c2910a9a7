//! Stratified bootstrap confidence intervals, percentile method: rliable's
//! `get_interval_estimates` (Agarwal et al. 2021, section 4.1 and appendix A.1), which resamples
//! runs with replacement within each task, recomputes the statistic, and takes the
//! `(1 − c)/2` and `(1 + c)/2` percentiles of the recomputed values (arch's
//! `conf_int(method="percentile")`, numpy's linear percentile).
//!
//! [`Bootstrap`] holds the settings shared by every bootstrap of the crate (resamples,
//! confidence level, seed); [`Interval`] and [`Estimate`] are what they return.

use crate::resample::Ranked;
use crate::{Sample, Statistic, StatsError, error::finite};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Settings of a bootstrap. The same settings and data give the same interval, bit for bit.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bootstrap {
    /// Number of resamples (default 10,000; rliable's default is 50,000 for interval
    /// estimates and 2,000 for performance profiles).
    pub resamples: usize,
    /// Coverage of the two-sided interval, strictly between 0 and 1 (default 0.95).
    pub confidence: f64,
    /// Seed of the ChaCha8 streams the resamples are drawn from (default 0). Each resampled
    /// cell has its own stream of this seed, numbered by the cell's position in the call.
    pub seed: u64,
}

impl Default for Bootstrap {
    fn default() -> Self {
        Self {
            resamples: 10_000,
            confidence: 0.95,
            seed: 0,
        }
    }
}

impl Bootstrap {
    /// The default settings with another seed.
    pub fn seeded(seed: u64) -> Self {
        Self {
            seed,
            ..Self::default()
        }
    }

    /// [`StatsError::NoResamples`] or [`StatsError::InvalidConfidence`] for unusable settings.
    pub(crate) fn validate(&self) -> Result<(), StatsError> {
        if self.resamples == 0 {
            return Err(StatsError::NoResamples);
        }
        if !(self.confidence > 0.0 && self.confidence < 1.0) {
            return Err(StatsError::InvalidConfidence(self.confidence));
        }
        Ok(())
    }

    /// The random stream of the cell at position `stream` of a call.
    pub(crate) fn rng(&self, stream: u64) -> ChaCha8Rng {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(stream);
        rng
    }

    /// The percentile interval of the bootstrap `replicates` (reorders them).
    pub(crate) fn interval(
        &self,
        replicates: &mut [f64],
        what: &'static str,
    ) -> Result<Interval, StatsError> {
        replicates.sort_unstable_by(f64::total_cmp);
        let tail = (1.0 - self.confidence) / 2.0;
        let low = finite(percentile(replicates, tail), what)?;
        let high = finite(percentile(replicates, 1.0 - tail), what)?;
        Ok(Interval { low, high })
    }
}

/// A two-sided confidence interval `[low, high]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    /// Lower bound.
    pub low: f64,
    /// Upper bound.
    pub high: f64,
}

impl Interval {
    /// Whether `value` lies in the closed interval.
    pub fn contains(&self, value: f64) -> bool {
        self.low <= value && value <= self.high
    }

    /// `high − low`.
    pub fn width(&self) -> f64 {
        self.high - self.low
    }
}

/// A point estimate with its bootstrap confidence interval.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    /// The statistic of the sample itself.
    pub point: f64,
    /// Its percentile bootstrap confidence interval.
    pub ci: Interval,
}

/// `statistic` of `sample` with its stratified bootstrap confidence interval (percentile
/// method; rliable `get_interval_estimates(..., method="percentile")`).
///
/// Each of `config.resamples` resamples draws, within every task, as many runs as the task
/// has, uniformly with replacement (tasks are never resampled: rliable's default
/// `task_bootstrap=False`).
///
/// Errors: [`StatsError::NoResamples`], [`StatsError::InvalidConfidence`],
/// [`StatsError::NonFiniteParameter`] (a NaN `gamma`), [`StatsError::Overflow`].
pub fn interval_estimate(
    sample: &Sample,
    statistic: Statistic,
    config: &Bootstrap,
) -> Result<Estimate, StatsError> {
    config.validate()?;
    let point = statistic.evaluate(sample)?;
    let ranked = Ranked::new(sample);
    let mut draw = ranked.draw();
    let mut rng = config.rng(0);
    let mut replicates: Vec<f64> = (0..config.resamples)
        .map(|_| {
            ranked.resample(&mut rng, &mut draw);
            ranked.evaluate(statistic, &mut draw)
        })
        .collect();
    let ci = config.interval(&mut replicates, statistic.name())?;
    Ok(Estimate { point, ci })
}

/// Several statistics of `sample`, each with its interval, from ONE set of resamples: every
/// resample is drawn once and evaluated for each statistic in turn, so k statistics cost about
/// one bootstrap, not k. Each statistic's interval is the one [`interval_estimate`] gives with
/// the same settings (same stream, same draws).
///
/// Errors: as [`interval_estimate`]'s.
pub fn interval_estimates(
    sample: &Sample,
    statistics: &[Statistic],
    config: &Bootstrap,
) -> Result<Vec<Estimate>, StatsError> {
    config.validate()?;
    let points = statistics
        .iter()
        .map(|s| s.evaluate(sample))
        .collect::<Result<Vec<_>, _>>()?;
    let ranked = Ranked::new(sample);
    let mut draw = ranked.draw();
    let mut rng = config.rng(0);
    let mut replicates = vec![Vec::with_capacity(config.resamples); statistics.len()];
    for _ in 0..config.resamples {
        ranked.resample(&mut rng, &mut draw);
        for (statistic, values) in statistics.iter().zip(&mut replicates) {
            values.push(ranked.evaluate(*statistic, &mut draw));
        }
    }
    statistics
        .iter()
        .zip(points)
        .zip(&mut replicates)
        .map(|((statistic, point), values)| {
            let ci = config.interval(values, statistic.name())?;
            Ok(Estimate { point, ci })
        })
        .collect()
}

/// The `q`-quantile of ascending `sorted` values by linear interpolation between the closest
/// ranks: position `q · (n − 1)` (numpy's default `percentile`, Hyndman & Fan type 7).
pub(crate) fn percentile(sorted: &[f64], q: f64) -> f64 {
    let position = q * (sorted.len() - 1) as f64;
    let below = position.floor();
    // position ∈ [0, n − 1]: the conversion is exact and in range.
    let i = below as usize;
    match sorted.get(i + 1) {
        Some(&next) => sorted[i] + (position - below) * (next - sorted[i]),
        None => sorted[i],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentile_interpolates_like_numpy() {
        let v = [1.0, 2.0, 3.0, 4.0, 10.0];
        // np.percentile([1,2,3,4,10], 50) = 3; position 0.5·4 = 2.
        assert_eq!(percentile(&v, 0.5), 3.0);
        // 2.5 %: position 0.1 → 1 + 0.1·(2 − 1) = 1.1.
        assert!((percentile(&v, 0.025) - 1.1).abs() < 1e-12);
        // 97.5 %: position 3.9 → 4 + 0.9·(10 − 4) = 9.4.
        assert!((percentile(&v, 0.975) - 9.4).abs() < 1e-12);
        assert_eq!(percentile(&v, 1.0), 10.0);
        assert_eq!(percentile(&v, 0.0), 1.0);
        assert_eq!(percentile(&[5.0], 0.975), 5.0);
        // numpy 2.4.6: np.percentile([4, 1, 7.5, 3, 3, 10, -2], [2.5, 97.5]) = [-1.55, 9.625].
        let mut w = [4.0, 1.0, 7.5, 3.0, 3.0, 10.0, -2.0];
        w.sort_unstable_by(f64::total_cmp);
        assert!((percentile(&w, 0.025) + 1.55).abs() < 1e-12);
        assert!((percentile(&w, 0.975) - 9.625).abs() < 1e-12);
    }

    #[test]
    fn several_statistics_from_one_set_of_resamples_equal_one_at_a_time() {
        let s = Sample::from_runs((0..57).map(|i| f64::from((i * 37) % 11) * 0.5).collect())
            .expect("ok");
        let all = [Statistic::Mean, Statistic::Median, Statistic::Iqm];
        let config = Bootstrap {
            resamples: 2000,
            ..Bootstrap::seeded(4)
        };
        let together = interval_estimates(&s, &all, &config).expect("ok");
        for (statistic, estimate) in all.iter().zip(&together) {
            assert_eq!(
                *estimate,
                interval_estimate(&s, *statistic, &config).expect("ok"),
                "{statistic:?}"
            );
        }
    }

    #[test]
    fn a_constant_sample_has_a_degenerate_interval() {
        let s = Sample::new(vec![vec![2.0; 5], vec![2.0; 3]]).expect("valid");
        for statistic in [Statistic::Mean, Statistic::Iqm, Statistic::Median] {
            let e = interval_estimate(&s, statistic, &Bootstrap::seeded(3)).expect("ok");
            assert_eq!(e.point, 2.0);
            assert_eq!(
                e.ci,
                Interval {
                    low: 2.0,
                    high: 2.0
                }
            );
        }
    }

    #[test]
    fn the_interval_holds_the_point_and_narrows_with_the_level() {
        let s = Sample::from_runs((0..40).map(|i| f64::from(i % 7) * 1.5).collect()).expect("ok");
        let wide = interval_estimate(&s, Statistic::Iqm, &Bootstrap::seeded(1)).expect("ok");
        let narrow = Bootstrap {
            confidence: 0.5,
            ..Bootstrap::seeded(1)
        };
        let narrow = interval_estimate(&s, Statistic::Iqm, &narrow).expect("ok");
        assert!(wide.ci.contains(wide.point), "{wide:?}");
        assert!(
            narrow.ci.width() < wide.ci.width(),
            "{narrow:?} vs {wide:?}"
        );
        assert!(wide.ci.low <= narrow.ci.low && narrow.ci.high <= wide.ci.high);
    }

    #[test]
    fn bad_settings_are_errors() {
        let s = Sample::from_runs(vec![1.0, 2.0]).expect("ok");
        let zero = Bootstrap {
            resamples: 0,
            ..Bootstrap::default()
        };
        assert_eq!(
            interval_estimate(&s, Statistic::Mean, &zero),
            Err(StatsError::NoResamples)
        );
        for confidence in [0.0, 1.0, -0.5, f64::NAN] {
            let c = Bootstrap {
                confidence,
                ..Bootstrap::default()
            };
            assert!(matches!(
                interval_estimate(&s, Statistic::Mean, &c),
                Err(StatsError::InvalidConfidence(_))
            ));
        }
        let gap = Statistic::OptimalityGap {
            gamma: f64::INFINITY,
        };
        assert!(matches!(
            interval_estimate(&s, gap, &Bootstrap::default()),
            Err(StatsError::NonFiniteParameter { name: "gamma", .. })
        ));
    }
}
