//! Point estimates of a [`Sample`]: the aggregate metrics of rliable's `metrics.py`
//! (Agarwal et al. 2021, "Deep Reinforcement Learning at the Edge of the Statistical
//! Precipice", section 4.3), computed directly from the scores. [`Statistic`] names them so
//! that the bootstrap ([`crate::interval_estimate`]) can recompute one on every resample.

use crate::{Sample, StatsError, error::finite};
use serde::{Deserialize, Serialize};

/// An aggregate statistic of a [`Sample`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "statistic")]
pub enum Statistic {
    /// [`mean`]: the mean over tasks of each task's mean (rliable `aggregate_mean`).
    Mean,
    /// [`median`]: the median of all scores pooled (numpy `median` of the flattened scores).
    Median,
    /// [`median_of_task_means`]: rliable's `aggregate_median`.
    MedianOfTaskMeans,
    /// [`iqm`]: the interquartile mean of all scores pooled (rliable `aggregate_iqm`).
    Iqm,
    /// [`optimality_gap`] at threshold `gamma` (rliable `aggregate_optimality_gap`).
    OptimalityGap {
        /// Scores above `gamma` count as `gamma`.
        gamma: f64,
    },
}

impl Statistic {
    /// The statistic of `sample`.
    ///
    /// Errors: [`StatsError::NonFiniteParameter`] for a NaN or infinite `gamma`,
    /// [`StatsError::Overflow`] when finite scores overflow the sums.
    pub fn evaluate(&self, sample: &Sample) -> Result<f64, StatsError> {
        self.validate()?;
        let value = match *self {
            Statistic::Mean => mean(sample),
            Statistic::Median => median(sample),
            Statistic::MedianOfTaskMeans => median_of_task_means(sample),
            Statistic::Iqm => iqm(sample),
            Statistic::OptimalityGap { gamma } => optimality_gap_unchecked(sample, gamma),
        };
        finite(value, self.name())
    }

    /// A short name for reports: `mean`, `median`, `median_of_task_means`, `iqm`,
    /// `optimality_gap`.
    pub fn name(&self) -> &'static str {
        match self {
            Statistic::Mean => "mean",
            Statistic::Median => "median",
            Statistic::MedianOfTaskMeans => "median_of_task_means",
            Statistic::Iqm => "iqm",
            Statistic::OptimalityGap { .. } => "optimality_gap",
        }
    }

    /// [`StatsError::NonFiniteParameter`] for an optimality gap with a NaN or infinite `gamma`.
    pub(crate) fn validate(&self) -> Result<(), StatsError> {
        match *self {
            Statistic::OptimalityGap { gamma } if !gamma.is_finite() => {
                Err(StatsError::NonFiniteParameter {
                    name: "gamma",
                    value: gamma,
                })
            }
            _ => Ok(()),
        }
    }
}

/// The mean over tasks of each task's mean score.
///
/// rliable `aggregate_mean`: `np.mean(np.mean(scores, axis=0))`. With the same number of runs
/// in every task it is the mean of all scores. Infinite only if the sums overflow.
pub fn mean(sample: &Sample) -> f64 {
    let tasks = sample.tasks();
    tasks.iter().map(|runs| mean_of(runs)).sum::<f64>() / tasks.len() as f64
}

/// The median of all scores pooled over runs and tasks: the middle score, or the mean of the
/// two middle ones for an even count (numpy `median` of the flattened scores).
///
/// rliable's aggregate median is [`median_of_task_means`]; with one task that is the mean,
/// which is why this pooled median is the crate's `median`.
pub fn median(sample: &Sample) -> f64 {
    median_of(&mut sample.scores().collect::<Vec<_>>())
}

/// The median over tasks of each task's mean score.
///
/// rliable `aggregate_median`: `np.median(np.mean(scores, axis=0))`.
pub fn median_of_task_means(sample: &Sample) -> f64 {
    let mut means: Vec<f64> = sample.tasks().iter().map(|runs| mean_of(runs)).collect();
    median_of(&mut means)
}

/// The interquartile mean: the mean of the pooled scores after dropping ⌊N/4⌋ of the `N`
/// scores from each end of their sorted order.
///
/// rliable `aggregate_iqm`: `scipy.stats.trim_mean(scores, proportiontocut=0.25,
/// axis=None)`, whose cut is `int(0.25 · N)` scores at each end. Fewer than 4 scores drop
/// none (the IQM is then the mean).
pub fn iqm(sample: &Sample) -> f64 {
    let mut scores: Vec<f64> = sample.scores().collect();
    scores.sort_unstable_by(f64::total_cmp);
    let cut = scores.len() / 4;
    mean_of(&scores[cut..scores.len() - cut])
}

/// The optimality gap: `gamma` minus the mean of the pooled scores, each capped at `gamma`,
/// i.e. how far the scores fall short of `gamma` on average.
///
/// rliable `aggregate_optimality_gap`: `gamma - np.mean(np.minimum(scores, gamma))` (with
/// `gamma = 1` for human-normalised scores). Lower is better.
///
/// Errors: [`StatsError::NonFiniteParameter`] for a NaN or infinite `gamma`,
/// [`StatsError::Overflow`] when the sum overflows.
pub fn optimality_gap(sample: &Sample, gamma: f64) -> Result<f64, StatsError> {
    Statistic::OptimalityGap { gamma }.evaluate(sample)
}

fn optimality_gap_unchecked(sample: &Sample, gamma: f64) -> f64 {
    let capped: f64 = sample.scores().map(|s| s.min(gamma)).sum();
    gamma - capped / sample.num_scores() as f64
}

/// Arithmetic mean of a non-empty slice.
fn mean_of(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len() as f64
}

/// Median of a non-empty slice (reorders it).
fn median_of(values: &mut [f64]) -> f64 {
    values.sort_unstable_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        (values[n / 2 - 1] + values[n / 2]) / 2.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn runs(values: &[f64]) -> Sample {
        Sample::from_runs(values.to_vec()).expect("valid sample")
    }

    #[test]
    fn iqm_of_one_to_eight_drops_two_from_each_end() {
        // N = 8, ⌊8/4⌋ = 2 dropped each end: mean(3, 4, 5, 6) = 18 / 4 = 4.5.
        let s = runs(&[8.0, 1.0, 7.0, 2.0, 6.0, 3.0, 5.0, 4.0]);
        assert_eq!(iqm(&s), 4.5);
    }

    #[test]
    fn iqm_floors_the_cut_and_pools_tasks() {
        // Pooled N = 7: ⌊7/4⌋ = 1 dropped each end. Sorted: 0 1 2 3 4 10 100;
        // keep 1 2 3 4 10 → 20 / 5 = 4.
        let s = Sample::new(vec![vec![100.0, 0.0, 3.0], vec![2.0, 10.0, 1.0, 4.0]]).expect("ok");
        assert_eq!(iqm(&s), 4.0);
        // N = 3: ⌊3/4⌋ = 0, nothing dropped: (1 + 2 + 9) / 3 = 4.
        assert_eq!(iqm(&runs(&[9.0, 1.0, 2.0])), 4.0);
        // N = 5: cut 1, keep 2 3 4 → 3 even with an outlier of 1e6.
        assert_eq!(iqm(&runs(&[1e6, 2.0, 3.0, 4.0, -7.0])), 3.0);
    }

    #[test]
    fn median_of_odd_and_even_counts() {
        // Sorted 1 3 5 → 3.
        assert_eq!(median(&runs(&[5.0, 1.0, 3.0])), 3.0);
        // Sorted 1 2 4 10 → (2 + 4) / 2 = 3.
        assert_eq!(median(&runs(&[10.0, 4.0, 1.0, 2.0])), 3.0);
        // Pooled over tasks: sorted 0 1 2 7 9 → 2.
        let s = Sample::new(vec![vec![9.0, 0.0], vec![7.0, 1.0, 2.0]]).expect("ok");
        assert_eq!(median(&s), 2.0);
    }

    #[test]
    fn mean_is_the_mean_of_task_means() {
        // Task means: (1 + 3) / 2 = 2 and (10) / 1 = 10; mean of means = 6,
        // not the pooled mean 14 / 3.
        let s = Sample::new(vec![vec![1.0, 3.0], vec![10.0]]).expect("ok");
        assert_eq!(mean(&s), 6.0);
        // One task: the plain mean, (1 + 2 + 3 + 6) / 4 = 3.
        assert_eq!(mean(&runs(&[1.0, 2.0, 3.0, 6.0])), 3.0);
    }

    #[test]
    fn median_of_task_means_is_rliables_aggregate_median() {
        // Task means 2, 10, 4 → median 4.
        let s = Sample::new(vec![vec![1.0, 3.0], vec![10.0], vec![4.0, 4.0, 4.0]]).expect("ok");
        assert_eq!(median_of_task_means(&s), 4.0);
    }

    #[test]
    fn optimality_gap_caps_scores_at_gamma() {
        // gamma 1: min(s, 1) = 0.5, 1, 1, 0 → mean 2.5 / 4 = 0.625; gap 0.375.
        let s = runs(&[0.5, 1.5, 1.0, 0.0]);
        assert_eq!(optimality_gap(&s, 1.0), Ok(0.375));
        assert_eq!(
            optimality_gap(&s, f64::NAN).map_err(|e| e.to_string()),
            Err("gamma = NaN is not a finite number".to_string())
        );
    }

    #[test]
    fn evaluate_dispatches_and_reports_overflow() {
        let s = runs(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(Statistic::Mean.evaluate(&s), Ok(2.5));
        assert_eq!(Statistic::Median.evaluate(&s), Ok(2.5));
        // N = 4, cut 1: mean(2, 3) = 2.5.
        assert_eq!(Statistic::Iqm.evaluate(&s), Ok(2.5));
        let huge = runs(&[f64::MAX, f64::MAX]);
        assert_eq!(
            Statistic::Mean.evaluate(&huge),
            Err(StatsError::Overflow { what: "mean" })
        );
    }
}
