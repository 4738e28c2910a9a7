//! Probability of improvement P(X > Y): the probability that a run of condition X scores
//! higher than a run of condition Y on the same task, ties counting one half, averaged over
//! tasks (Agarwal et al. 2021, section 4.3; rliable `probability_of_improvement`, which takes
//! scipy's Mann–Whitney U statistic divided by `n_x · n_y` per task).
//!
//! Its confidence interval resamples X and Y independently within each task (rliable's
//! `StratifiedIndependentBootstrap`).

use crate::bootstrap::{Bootstrap, Estimate};
use crate::{Sample, StatsError};
use rand::distr::{Distribution, Uniform};
use rand_chacha::ChaCha8Rng;

/// P(X > Y) averaged over tasks: per task, the Mann–Whitney `U` of X against Y divided by
/// `n_x · n_y`, i.e. the share of (x run, y run) pairs in which x scores higher, a tie counting
/// ½; then the mean over tasks (rliable `probability_of_improvement`).
///
/// 0.5 means neither tends to score higher; 1 that every x beats every y.
///
/// Errors: [`StatsError::LengthMismatch`] when X and Y have different numbers of tasks.
pub fn probability_of_improvement(x: &Sample, y: &Sample) -> Result<f64, StatsError> {
    let pairs = pairs(x, y)?;
    let mean = pairs.iter().map(TaskPair::point).sum::<f64>() / pairs.len() as f64;
    Ok(mean)
}

/// [`probability_of_improvement`] with its stratified bootstrap confidence interval
/// (percentile method): each resample draws, within every task, `n_x` runs of X and `n_y`
/// runs of Y with replacement, independently (X on stream 0 of `config.seed`, Y on stream 1).
///
/// Errors: as [`probability_of_improvement`], and [`StatsError::NoResamples`] or
/// [`StatsError::InvalidConfidence`] for unusable settings.
pub fn probability_of_improvement_ci(
    x: &Sample,
    y: &Sample,
    config: &Bootstrap,
) -> Result<Estimate, StatsError> {
    config.validate()?;
    let mut pairs = pairs(x, y)?;
    let tasks = pairs.len() as f64;
    let point = pairs.iter().map(TaskPair::point).sum::<f64>() / tasks;
    let (mut rng_x, mut rng_y) = (config.rng(0), config.rng(1));
    let mut replicates: Vec<f64> = (0..config.resamples)
        .map(|_| {
            let sum: f64 = (pairs.iter_mut())
                .map(|pair| pair.resampled(&mut rng_x, &mut rng_y))
                .sum();
            sum / tasks
        })
        .collect();
    let ci = config.interval(&mut replicates, "probability of improvement")?;
    Ok(Estimate { point, ci })
}

fn pairs(x: &Sample, y: &Sample) -> Result<Vec<TaskPair>, StatsError> {
    if x.num_tasks() != y.num_tasks() {
        return Err(StatsError::LengthMismatch {
            what: "probability of improvement: tasks of X and of Y",
            left: x.num_tasks(),
            right: y.num_tasks(),
        });
    }
    Ok((x.tasks().iter().zip(y.tasks()))
        .map(|(xs, ys)| TaskPair::new(xs, ys))
        .collect())
}

/// One task's runs of X and Y, by the distinct score each run has.
struct TaskPair {
    /// For each run of X, the index of its score among the distinct scores of X ∪ Y.
    x_group: Vec<usize>,
    /// The same for the runs of Y.
    y_group: Vec<usize>,
    /// Per distinct score, how many runs of X (and of Y) drew it; scratch of a resample.
    x_counts: Vec<u64>,
    y_counts: Vec<u64>,
}

impl TaskPair {
    fn new(xs: &[f64], ys: &[f64]) -> Self {
        let mut distinct: Vec<f64> = xs.iter().chain(ys).copied().collect();
        distinct.sort_unstable_by(f64::total_cmp);
        // `==` merges -0.0 and 0.0 as numpy's comparisons do.
        distinct.dedup();
        let group = |v: &f64| distinct.partition_point(|d| d < v);
        Self {
            x_group: xs.iter().map(group).collect(),
            y_group: ys.iter().map(group).collect(),
            x_counts: vec![0; distinct.len()],
            y_counts: vec![0; distinct.len()],
        }
    }

    /// P(X > Y) of the task's runs as they are.
    fn point(&self) -> f64 {
        let mut x_counts = vec![0; self.x_counts.len()];
        let mut y_counts = vec![0; self.y_counts.len()];
        self.x_group.iter().for_each(|&g| x_counts[g] += 1);
        self.y_group.iter().for_each(|&g| y_counts[g] += 1);
        self.share(&x_counts, &y_counts)
    }

    /// P(X > Y) of one resample of the task's runs of X and of Y.
    fn resampled(&mut self, rng_x: &mut ChaCha8Rng, rng_y: &mut ChaCha8Rng) -> f64 {
        draw_counts(&self.x_group, rng_x, &mut self.x_counts);
        draw_counts(&self.y_group, rng_y, &mut self.y_counts);
        self.share(&self.x_counts, &self.y_counts)
    }

    /// `U / (n_x · n_y)` from the counts per distinct score, ascending: each x beats the
    /// y below it and ties half of those equal to it.
    fn share(&self, x_counts: &[u64], y_counts: &[u64]) -> f64 {
        // Twice U, to stay in integers: Σ x · (2 · y below + y equal).
        let (mut twice_u, mut y_below) = (0u64, 0u64);
        for (&cx, &cy) in x_counts.iter().zip(y_counts) {
            twice_u += cx * (2 * y_below + cy);
            y_below += cy;
        }
        let pairs = self.x_group.len() as f64 * self.y_group.len() as f64;
        twice_u as f64 / (2.0 * pairs)
    }
}

/// Draws `groups.len()` runs with replacement into `counts` (how many fell on each group).
fn draw_counts(groups: &[usize], rng: &mut ChaCha8Rng, counts: &mut [u64]) {
    counts.fill(0);
    let runs = Uniform::new(0, groups.len()).expect("a Sample's tasks have runs");
    for _ in 0..groups.len() {
        counts[groups[runs.sample(rng)]] += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn runs(values: &[f64]) -> Sample {
        Sample::from_runs(values.to_vec()).expect("valid sample")
    }

    #[test]
    fn hand_computed_with_ties() {
        // X = {1, 2, 3}, Y = {2, 2, 0}; 9 pairs:
        //   x=1: beats 0 → 1
        //   x=2: beats 0, ties 2 and 2 → 1 + ½ + ½ = 2
        //   x=3: beats all three → 3
        // U = 6, P = 6 / 9 = 2/3.
        let p = probability_of_improvement(&runs(&[1.0, 2.0, 3.0]), &runs(&[2.0, 2.0, 0.0]));
        assert!((p.expect("same tasks") - 2.0 / 3.0).abs() < 1e-15);
        // The other way: Y beats X in 9 − 6 = 3 "points" → 1/3.
        let q = probability_of_improvement(&runs(&[2.0, 2.0, 0.0]), &runs(&[1.0, 2.0, 3.0]));
        assert!((q.expect("same tasks") - 1.0 / 3.0).abs() < 1e-15);
    }

    #[test]
    fn hand_computed_over_two_tasks_of_different_sizes() {
        // Task 0: X = {5}, Y = {1, 5, 9, 2}: beats 1 and 2, ties 5 → 2.5 / 4 = 0.625.
        // Task 1: X = {0, 0}, Y = {0}: two ties → 1 / 2 = 0.5.
        // Mean over tasks: (0.625 + 0.5) / 2 = 0.5625.
        let x = Sample::new(vec![vec![5.0], vec![0.0, 0.0]]).expect("ok");
        let y = Sample::new(vec![vec![1.0, 5.0, 9.0, 2.0], vec![0.0]]).expect("ok");
        assert_eq!(probability_of_improvement(&x, &y), Ok(0.5625));
    }

    #[test]
    fn identical_samples_give_one_half_and_dominance_gives_one() {
        let a = runs(&[3.0, 1.0, 4.0, 1.0, 5.0]);
        assert_eq!(probability_of_improvement(&a, &a), Ok(0.5));
        let high = runs(&[10.0, 11.0]);
        assert_eq!(probability_of_improvement(&high, &a), Ok(1.0));
        assert_eq!(probability_of_improvement(&a, &high), Ok(0.0));
        // -0.0 ties with 0.0.
        assert_eq!(
            probability_of_improvement(&runs(&[-0.0]), &runs(&[0.0])),
            Ok(0.5)
        );
    }

    #[test]
    fn mismatched_task_counts_are_an_error() {
        let two = Sample::new(vec![vec![1.0], vec![2.0]]).expect("ok");
        let err = probability_of_improvement(&two, &runs(&[1.0])).expect_err("2 vs 1 tasks");
        assert!(matches!(
            err,
            StatsError::LengthMismatch {
                left: 2,
                right: 1,
                ..
            }
        ));
        assert!(err.to_string().contains("tasks of X and of Y"), "{err}");
    }

    #[test]
    fn the_interval_holds_the_point_and_is_deterministic() {
        let x = runs(&[3.0, 4.5, 2.0, 5.0, 4.0, 3.5, 6.0, 1.0]);
        let y = runs(&[2.0, 3.0, 1.5, 4.0, 2.5, 0.5, 3.0, 2.0]);
        let config = Bootstrap::seeded(11);
        let e = probability_of_improvement_ci(&x, &y, &config).expect("ok");
        assert_eq!(Ok(e.point), probability_of_improvement(&x, &y));
        assert!(
            e.ci.contains(e.point) && e.ci.high <= 1.0 && e.ci.low >= 0.0,
            "{e:?}"
        );
        assert_eq!(probability_of_improvement_ci(&x, &y, &config), Ok(e));
    }

    #[test]
    fn a_clear_improvement_has_an_interval_above_one_half() {
        // Y = 0, 1, …, 19 and X = 10, 11, …, 29: 400 pairs. x = 10 + i loses to the
        // y = j > 10 + i: 9 + 8 + … + 1 = 45 pairs; ties x = y for i = 0..9: 10 pairs; wins
        // 400 − 45 − 10 = 345. U = 345 + 10 · ½ = 350, P = 350 / 400 = 0.875.
        let y: Vec<f64> = (0..20).map(f64::from).collect();
        let x: Vec<f64> = y.iter().map(|v| v + 10.0).collect();
        let e =
            probability_of_improvement_ci(&runs(&x), &runs(&y), &Bootstrap::seeded(3)).expect("ok");
        assert_eq!(e.point, 0.875);
        assert!(e.ci.low > 0.5 && e.ci.contains(0.875), "{e:?}");
    }
}
