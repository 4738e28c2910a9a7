//! Bootstrap benchmark: `cargo bench -p lida_stats --bench bootstrap`.
//!
//! Measures the size `lida report` must handle: 10,000 runs of one task (scores drawn once
//! from a seeded ChaCha8 stream), 10,000 resamples each:
//! 1. the IQM's interval ([`interval_estimate`] with [`Statistic::Iqm`]);
//! 2. the mean's and the median's intervals;
//! 3. the probability of improvement of two such cells with its interval;
//! 4. a performance profile at 101 thresholds.
//!
//! Each figure is the median of several repetitions; nothing here is asserted.

use lida_stats::{
    Bootstrap, Sample, Statistic, interval_estimate, performance_profile,
    probability_of_improvement_ci, thresholds,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::{Duration, Instant};

const RUNS: usize = 10_000;
const REPETITIONS: usize = 5;

fn cell(seed: u64, shift: f64) -> Sample {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    Sample::from_runs(
        (0..RUNS)
            .map(|_| shift + rng.random::<f64>() * 10.0)
            .collect(),
    )
    .expect("finite scores")
}

fn median_time(mut f: impl FnMut()) -> Duration {
    let mut times: Vec<Duration> = (0..REPETITIONS)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed()
        })
        .collect();
    times.sort();
    times[REPETITIONS / 2]
}

fn main() {
    let (x, y) = (cell(1, 0.0), cell(2, 0.5));
    let config = Bootstrap::seeded(7);
    println!(
        "{RUNS} runs, {} resamples, median of {REPETITIONS}",
        config.resamples
    );
    for statistic in [Statistic::Iqm, Statistic::Mean, Statistic::Median] {
        let t = median_time(|| {
            std::hint::black_box(interval_estimate(&x, statistic, &config).expect("valid"));
        });
        println!(
            "interval_estimate({}): {:.3} s",
            statistic.name(),
            t.as_secs_f64()
        );
    }
    let t = median_time(|| {
        std::hint::black_box(probability_of_improvement_ci(&x, &y, &config).expect("valid"));
    });
    println!("probability_of_improvement_ci: {:.3} s", t.as_secs_f64());
    let taus = thresholds(0.0, 10.0, 101).expect("valid");
    let t = median_time(|| {
        std::hint::black_box(performance_profile(&x, &taus, &config).expect("valid"));
    });
    println!(
        "performance_profile (101 thresholds): {:.3} s",
        t.as_secs_f64()
    );
}
