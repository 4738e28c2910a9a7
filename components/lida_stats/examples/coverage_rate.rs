//! Measures how often the 95 % percentile bootstrap interval covers the true value, for the
//! setting of `tests/coverage.rs` (n = 30 runs from Normal(5, 2), 10,000 resamples), over many
//! more repetitions than the test's 100:
//!
//! `cargo run --release -p lida_stats --example coverage_rate -- [REPETITIONS] [RUNS]`
//!
//! (defaults 2,000 and 30). The test only checks a floor; this prints the rate itself (the
//! rates it gave are quoted at the top of `tests/coverage.rs`).

use lida_stats::{Bootstrap, Sample, Statistic, interval_estimate};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use statrs::distribution::{ContinuousCDF, Normal};

fn main() {
    let mut args = std::env::args().skip(1);
    let repetitions: u64 = args
        .next()
        .map_or(2_000, |a| a.parse().expect("REPETITIONS"));
    let runs: usize = args.next().map_or(30, |a| a.parse().expect("RUNS"));
    let normal = Normal::new(5.0, 2.0).expect("valid normal");
    for statistic in [Statistic::Mean, Statistic::Iqm, Statistic::Median] {
        let mut hits = 0;
        for rep in 0..repetitions {
            // A different seed range from the test's (0..100), so the rate is not its echo.
            let mut rng = ChaCha8Rng::seed_from_u64(1_000_000 + rep);
            let scores = (0..runs)
                .map(|_| {
                    let u = (rng.random::<f64>() + f64::EPSILON).min(1.0 - f64::EPSILON);
                    normal.inverse_cdf(u)
                })
                .collect();
            let sample = Sample::from_runs(scores).expect("finite draws");
            let config = Bootstrap::seeded(2_000_000 + rep);
            let estimate = interval_estimate(&sample, statistic, &config).expect("valid");
            hits += u64::from(estimate.ci.contains(5.0));
        }
        let rate = hits as f64 / repetitions as f64;
        // Binomial standard error of the rate.
        let se = (rate * (1.0 - rate) / repetitions as f64).sqrt();
        println!(
            "{:>6}: covered {hits} of {repetitions} = {:.1} % ± {:.1} %",
            statistic.name(),
            100.0 * rate,
            100.0 * se
        );
    }
}
