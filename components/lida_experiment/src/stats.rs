//! Descriptive statistics of the experiment: the mean across seeds with a
//! two-sided 95 % confidence interval of the mean (Student t, n − 1 degrees
//! of freedom), for single numbers ([`mean_ci95`]) and point-wise for the
//! pusher's reward curves ([`mean_curve`]).

use crate::{ExperimentError, RunRecord};
use serde::{Deserialize, Serialize};
use statrs::distribution::{ContinuousCDF, StudentsT};

/// Mean and two-sided 95 % confidence interval of the mean of a sample.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct MeanCi {
    /// Arithmetic mean.
    pub mean: f64,
    /// `[low, high]` = mean ∓ t(0.975, n − 1) · std_dev / √n; `[mean, mean]`
    /// when n = 1.
    pub ci95: [f64; 2],
    /// Sample size.
    pub n: usize,
    /// Sample standard deviation (divisor n − 1); 0 when n = 1.
    pub std_dev: f64,
}

impl MeanCi {
    /// Half the width of the confidence interval.
    pub fn half_width(&self) -> f64 {
        (self.ci95[1] - self.ci95[0]) / 2.0
    }
}

/// The 0.975 quantile of Student's t distribution with `dof` degrees of
/// freedom.
fn t_quantile_975(dof: usize) -> Result<f64, ExperimentError> {
    // Sample sizes are far below 2^53: the conversion is exact.
    let t = StudentsT::new(0.0, 1.0, dof as f64)
        .map_err(|e| ExperimentError::InvalidProtocol(format!("Student t with {dof} dof: {e}")))?;
    Ok(t.inverse_cdf(0.975))
}

/// Mean and two-sided 95 % confidence interval of the mean of `values`,
/// Student t with n − 1 degrees of freedom.
///
/// One value gives `ci95 = [mean, mean]` and `std_dev = 0`. No values give
/// [`ExperimentError::EmptySample`]; a NaN or infinite value gives
/// [`ExperimentError::NonFinite`], and values whose statistics overflow
/// `f64` give [`ExperimentError::Overflow`], so the result is always finite
/// (and representable in JSON).
pub fn mean_ci95(values: &[f64]) -> Result<MeanCi, ExperimentError> {
    if values.is_empty() {
        return Err(ExperimentError::EmptySample);
    }
    if let Some((index, &value)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(ExperimentError::NonFinite { index, value });
    }
    let n = values.len();
    let nf = n as f64;
    // Shifted by the first value: identical values give exactly that value
    // and a zero spread, and large offsets lose less precision.
    let shift = values[0];
    let mean = shift + values.iter().map(|v| v - shift).sum::<f64>() / nf;
    let (std_dev, ci95) = if n == 1 {
        (0.0, [mean, mean])
    } else {
        let ss: f64 = values.iter().map(|v| (v - mean) * (v - mean)).sum();
        let std_dev = (ss / (nf - 1.0)).sqrt();
        let half = t_quantile_975(n - 1)? * std_dev / nf.sqrt();
        (std_dev, [mean - half, mean + half])
    };
    if !(mean.is_finite() && std_dev.is_finite() && ci95.iter().all(|c| c.is_finite())) {
        return Err(ExperimentError::Overflow);
    }
    Ok(MeanCi {
        mean,
        ci95,
        n,
        std_dev,
    })
}

/// Point-wise mean and 95 % confidence interval across `runs` of the
/// pusher's average-reward curves (`RunRecord::pusher_reward_curve`).
///
/// All curves must have the same length, otherwise
/// [`ExperimentError::CurveLengthMismatch`]; no runs give
/// [`ExperimentError::EmptySample`]. Curves of length 0 give an empty
/// result.
pub fn mean_curve(runs: &[RunRecord]) -> Result<Vec<MeanCi>, ExperimentError> {
    let first = runs.first().ok_or(ExperimentError::EmptySample)?;
    let len = first.pusher_reward_curve.len();
    if let Some(bad) = runs.iter().find(|r| r.pusher_reward_curve.len() != len) {
        return Err(ExperimentError::CurveLengthMismatch {
            condition: bad.condition.clone(),
            first_seed: first.seed,
            expected: len,
            seed: bad.seed,
            found: bad.pusher_reward_curve.len(),
        });
    }
    let mut column = Vec::with_capacity(runs.len());
    (0..len)
        .map(|i| {
            column.clear();
            column.extend(runs.iter().map(|r| r.pusher_reward_curve[i]));
            mean_ci95(&column).map_err(|e| {
                e.context(format!(
                    "condition `{}`, reward curve point {i}",
                    first.condition
                ))
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn hand_computed_four_values() {
        let m = mean_ci95(&[1.0, 2.0, 3.0, 4.0]).expect("finite sample");
        assert_eq!(m.n, 4);
        assert!(close(m.mean, 2.5, 1e-12));
        // sd = sqrt(5/3) = 1.2909944...
        assert!(close(m.std_dev, 1.290_994_448_7, 1e-9), "{}", m.std_dev);
        // t(0.975, 3) = 3.182446305; half width = 3.182446305 * 1.290994449 / 2
        let half = 3.182_446_305_284_263 * 1.290_994_448_735_805_6 / 2.0;
        assert!(close(half, 2.0543, 1e-4));
        assert!(close(m.ci95[0], 2.5 - half, 1e-6), "{:?}", m.ci95);
        assert!(close(m.ci95[1], 2.5 + half, 1e-6), "{:?}", m.ci95);
        assert!(close(m.half_width(), half, 1e-6));
    }

    #[test]
    fn hand_computed_two_values() {
        // t(0.975, 1) = 12.7062047; sd = sqrt(2); half = 12.7062047 * sqrt(2)/sqrt(2)
        let m = mean_ci95(&[1.0, 3.0]).expect("finite sample");
        assert!(close(m.mean, 2.0, 1e-12));
        assert!(close(m.std_dev, std::f64::consts::SQRT_2, 1e-12));
        assert!(close(m.ci95[0], 2.0 - 12.706_204_736, 1e-6), "{:?}", m.ci95);
        assert!(close(m.ci95[1], 2.0 + 12.706_204_736, 1e-6), "{:?}", m.ci95);
    }

    #[test]
    fn t_quantile_for_many_dof_tends_to_normal() {
        assert!(close(
            t_quantile_975(30).expect("dof > 0"),
            2.042_272_456,
            1e-6
        ));
        assert!(close(
            t_quantile_975(10_000).expect("dof > 0"),
            1.960_201,
            1e-4
        ));
    }

    #[test]
    fn one_value_has_a_degenerate_interval() {
        let m = mean_ci95(&[0.75]).expect("one value");
        assert_eq!(
            m,
            MeanCi {
                mean: 0.75,
                ci95: [0.75, 0.75],
                n: 1,
                std_dev: 0.0
            }
        );
    }

    #[test]
    fn identical_values_have_a_degenerate_interval() {
        let m = mean_ci95(&[0.5, 0.5, 0.5]).expect("finite sample");
        assert_eq!(m.ci95, [0.5, 0.5]);
        assert_eq!(m.std_dev, 0.0);
    }

    #[test]
    fn no_values_is_an_error() {
        assert!(matches!(mean_ci95(&[]), Err(ExperimentError::EmptySample)));
    }

    #[test]
    fn non_finite_values_are_errors() {
        assert!(matches!(
            mean_ci95(&[1.0, f64::NAN]),
            Err(ExperimentError::NonFinite { index: 1, .. })
        ));
        assert!(matches!(
            mean_ci95(&[f64::INFINITY]),
            Err(ExperimentError::NonFinite { index: 0, .. })
        ));
        assert!(matches!(
            mean_ci95(&[f64::MAX, -f64::MAX]),
            Err(ExperimentError::Overflow)
        ));
    }

    #[test]
    fn mean_curve_is_pointwise() {
        let runs: Vec<_> = (7..10).map(|s| test_support::run("c", s, 1.0)).collect();
        let curve = mean_curve(&runs).expect("equal lengths");
        assert_eq!(curve.len(), 4);
        // Point 0 is 0.1 * seed for seeds 7, 8, 9.
        assert!(close(curve[0].mean, 0.8, 1e-12));
        assert_eq!(curve[0].n, 3);
        // Point 1 is 0.2 for every seed.
        assert_eq!(curve[1].ci95, [0.2, 0.2]);
        let last: Vec<f64> = runs.iter().map(|r| r.pusher_reward_curve[3]).collect();
        let expected = mean_ci95(&last).expect("finite");
        assert!(close(expected.mean, 0.33, 1e-12));
        assert_eq!(curve[3], expected);
    }

    #[test]
    fn mean_curve_rejects_mismatched_lengths() {
        let mut runs: Vec<_> = (7..10).map(|s| test_support::run("c", s, 1.0)).collect();
        runs[2].pusher_reward_curve.pop();
        match mean_curve(&runs) {
            Err(ExperimentError::CurveLengthMismatch {
                condition,
                first_seed,
                expected,
                seed,
                found,
            }) => {
                assert_eq!(
                    (condition.as_str(), first_seed, expected, seed, found),
                    ("c", 7, 4, 9, 3)
                );
            }
            other => panic!("expected a length mismatch, got {other:?}"),
        }
    }

    #[test]
    fn mean_curve_of_no_runs_is_an_error() {
        assert!(matches!(mean_curve(&[]), Err(ExperimentError::EmptySample)));
    }
}
