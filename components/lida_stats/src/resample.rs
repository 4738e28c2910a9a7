//! The stratified bootstrap's inner loop (rliable's `StratifiedBootstrap`, Agarwal et al.
//! 2021, appendix A.1): draw, within each task, as many runs as it has, with replacement.
//!
//! A resample is kept as a count per score rather than as a copy of the scores: the pooled
//! scores are sorted once ([`Ranked::new`]), each draw adds one to its score's count
//! ([`Ranked::resample`]), and the order statistics (median, IQM) and threshold fractions
//! (performance profiles) are then one linear walk over the counts ([`Ranked::evaluate`]).
//! Nothing is allocated or sorted per resample.

use crate::{Sample, Statistic};
use rand::distr::{Distribution, Uniform};
use rand_chacha::ChaCha8Rng;

/// A sample prepared for resampling.
pub(crate) struct Ranked {
    /// All scores pooled, ascending.
    sorted: Vec<f64>,
    /// All scores task by task, in the sample's order.
    values: Vec<f64>,
    /// For each entry of `values`, the index of its score in `sorted`.
    ranks: Vec<usize>,
    /// Task `t` holds `values[bounds[t]..bounds[t + 1]]`.
    bounds: Vec<usize>,
    /// Per task, the uniform distribution of its run indices (built once: drawing from a
    /// prepared `Uniform` takes half the random bits of `random_range` and no division).
    runs: Vec<Uniform<usize>>,
}

/// One resample (or the sample itself): how often each sorted score was drawn.
pub(crate) struct Draw {
    /// `counts[r]`: how many times `sorted[r]` was drawn.
    pub(crate) counts: Vec<usize>,
    /// Per task, the sum of its drawn scores.
    task_sums: Vec<f64>,
    /// Scratch for the task means of [`Statistic::MedianOfTaskMeans`].
    scratch: Vec<f64>,
}

impl Ranked {
    pub(crate) fn new(sample: &Sample) -> Self {
        let values: Vec<f64> = sample.scores().collect();
        let mut bounds = Vec::with_capacity(sample.num_tasks() + 1);
        bounds.push(0);
        for runs in sample.tasks() {
            bounds.push(bounds[bounds.len() - 1] + runs.len());
        }
        let mut order: Vec<usize> = (0..values.len()).collect();
        order.sort_unstable_by(|&a, &b| values[a].total_cmp(&values[b]));
        let mut ranks = vec![0; values.len()];
        for (rank, &index) in order.iter().enumerate() {
            ranks[index] = rank;
        }
        let sorted = order.iter().map(|&i| values[i]).collect();
        let runs = (sample.tasks().iter())
            .map(|task| Uniform::new(0, task.len()).expect("a Sample's tasks have runs"))
            .collect();
        Self {
            sorted,
            values,
            ranks,
            bounds,
            runs,
        }
    }

    /// The pooled scores, ascending.
    pub(crate) fn sorted(&self) -> &[f64] {
        &self.sorted
    }

    /// An empty draw of the right sizes.
    pub(crate) fn draw(&self) -> Draw {
        let tasks = self.bounds.len() - 1;
        Draw {
            counts: vec![0; self.sorted.len()],
            task_sums: vec![0.0; tasks],
            scratch: Vec::with_capacity(tasks),
        }
    }

    /// Overwrites `draw` with one stratified resample: within each task, as many runs as the
    /// task has, uniformly with replacement.
    pub(crate) fn resample(&self, rng: &mut ChaCha8Rng, draw: &mut Draw) {
        draw.counts.fill(0);
        for (t, sum) in draw.task_sums.iter_mut().enumerate() {
            let (start, runs) = (self.bounds[t], self.bounds[t + 1] - self.bounds[t]);
            let mut s = 0.0;
            for _ in 0..runs {
                let j = start + self.runs[t].sample(rng);
                draw.counts[self.ranks[j]] += 1;
                s += self.values[j];
            }
            *sum = s;
        }
    }

    /// `statistic` of the resample in `draw`. The statistic must be valid.
    pub(crate) fn evaluate(&self, statistic: Statistic, draw: &mut Draw) -> f64 {
        let n = self.sorted.len();
        match statistic {
            Statistic::Mean => {
                let tasks = draw.task_sums.len();
                (0..tasks).map(|t| self.task_mean(draw, t)).sum::<f64>() / tasks as f64
            }
            Statistic::Median if n % 2 == 1 => self.order_statistic(&draw.counts, n / 2),
            Statistic::Median => {
                let low = self.order_statistic(&draw.counts, n / 2 - 1);
                (low + self.order_statistic(&draw.counts, n / 2)) / 2.0
            }
            Statistic::MedianOfTaskMeans => {
                let mut means = std::mem::take(&mut draw.scratch);
                means.clear();
                means.extend((0..draw.task_sums.len()).map(|t| self.task_mean(draw, t)));
                means.sort_unstable_by(f64::total_cmp);
                let m = means.len();
                let median = if m % 2 == 1 {
                    means[m / 2]
                } else {
                    (means[m / 2 - 1] + means[m / 2]) / 2.0
                };
                draw.scratch = means;
                median
            }
            Statistic::Iqm => self.trimmed_mean(&draw.counts, n / 4),
            Statistic::OptimalityGap { gamma } => {
                let capped: f64 = (draw.counts.iter().zip(&self.sorted))
                    .map(|(&c, &s)| c as f64 * s.min(gamma))
                    .sum();
                gamma - capped / n as f64
            }
        }
    }

    fn task_mean(&self, draw: &Draw, t: usize) -> f64 {
        draw.task_sums[t] / (self.bounds[t + 1] - self.bounds[t]) as f64
    }

    /// The `k`-th smallest (from 0) of the drawn scores.
    fn order_statistic(&self, counts: &[usize], k: usize) -> f64 {
        let mut seen = 0;
        for (&c, &score) in counts.iter().zip(&self.sorted) {
            seen += c;
            if seen > k {
                return score;
            }
        }
        unreachable!("a draw has as many scores as the sample")
    }

    /// The mean of the drawn scores at sorted positions `cut..n - cut`.
    fn trimmed_mean(&self, counts: &[usize], cut: usize) -> f64 {
        let end = self.sorted.len() - cut;
        let (mut position, mut sum) = (0, 0.0);
        for (&c, &score) in counts.iter().zip(&self.sorted) {
            let next = position + c;
            let kept = next.min(end).saturating_sub(position.max(cut));
            sum += kept as f64 * score;
            position = next;
            if position >= end {
                break;
            }
        }
        sum / (end - cut) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// Makes `draw` the sample itself: every score once.
    fn identity(ranked: &Ranked, draw: &mut Draw) {
        draw.counts.fill(1);
        for (t, sum) in draw.task_sums.iter_mut().enumerate() {
            *sum = ranked.values[ranked.bounds[t]..ranked.bounds[t + 1]]
                .iter()
                .sum();
        }
    }

    fn sample() -> Sample {
        Sample::new(vec![
            vec![3.5, -1.0, 2.0, 2.0, 8.25],
            vec![0.5, 4.0, 4.0],
            vec![7.0, -3.0, 1.5, 6.0, 0.0, 2.0],
        ])
        .expect("valid")
    }

    const STATISTICS: [Statistic; 5] = [
        Statistic::Mean,
        Statistic::Median,
        Statistic::MedianOfTaskMeans,
        Statistic::Iqm,
        Statistic::OptimalityGap { gamma: 3.0 },
    ];

    /// The counted evaluation of the sample itself agrees with the direct point estimates
    /// of `statistic.rs`, which sort and sum the scores instead.
    #[test]
    fn identity_draw_matches_the_direct_statistics() {
        let s = sample();
        let ranked = Ranked::new(&s);
        let mut draw = ranked.draw();
        identity(&ranked, &mut draw);
        for statistic in STATISTICS {
            let direct = statistic.evaluate(&s).expect("finite");
            let counted = ranked.evaluate(statistic, &mut draw);
            assert!(
                (direct - counted).abs() < 1e-12,
                "{statistic:?}: {direct} vs {counted}"
            );
        }
    }

    /// A resample evaluated through counts agrees with the statistic of the resampled scores
    /// written out as a new sample.
    #[test]
    fn counted_resample_matches_the_written_out_resample() {
        let s = sample();
        let ranked = Ranked::new(&s);
        let mut draw = ranked.draw();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for _ in 0..50 {
            ranked.resample(&mut rng, &mut draw);
            // Rebuild the resample per task from the counts: each task's draws are the
            // scores whose rank belongs to that task, as often as drawn.
            let mut tasks = vec![Vec::new(); s.num_tasks()];
            for (t, task) in tasks.iter_mut().enumerate() {
                for j in ranked.bounds[t]..ranked.bounds[t + 1] {
                    let rank = ranked.ranks[j];
                    task.extend(std::iter::repeat_n(ranked.sorted[rank], draw.counts[rank]));
                }
            }
            let written = Sample::new(tasks).expect("every task keeps its run count");
            for (t, runs) in written.tasks().iter().enumerate() {
                assert_eq!(runs.len(), s.tasks()[t].len(), "task {t} keeps its size");
            }
            for statistic in STATISTICS {
                let direct = statistic.evaluate(&written).expect("finite");
                let counted = ranked.evaluate(statistic, &mut draw);
                assert!(
                    (direct - counted).abs() < 1e-12,
                    "{statistic:?}: {direct} vs {counted}"
                );
            }
        }
    }
}
