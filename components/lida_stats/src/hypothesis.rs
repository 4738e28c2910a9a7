//! Classical tests for a family of pairwise comparisons: Welch's unequal-variance t-test
//! (Welch 1947, "The generalization of 'Student's' problem when several different population
//! variances are involved"; as scipy's `ttest_ind(equal_var=False)`) and the Holm–Bonferroni
//! step-down correction of its p values (Holm 1979, "A simple sequentially rejective multiple
//! test procedure"; as statsmodels' `multipletests(method="holm")`).

use crate::StatsError;
use crate::error::{check_finite, finite};
use serde::{Deserialize, Serialize};
use statrs::distribution::{ContinuousCDF, StudentsT};

/// The result of [`welch_t_test`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct WelchTest {
    /// `mean(x) − mean(y)`.
    pub mean_difference: f64,
    /// The t statistic `(mean(x) − mean(y)) / √(s_x²/n_x + s_y²/n_y)`.
    pub t: f64,
    /// The Welch–Satterthwaite degrees of freedom (not an integer in general).
    pub df: f64,
    /// The two-sided p value `2 · P(T_df > |t|)`.
    pub p_value: f64,
}

/// Welch's two-sided t-test of equal means for samples `x` and `y` with possibly different
/// variances (scipy `ttest_ind(x, y, equal_var=False)`).
///
/// Sample variances use `n − 1`; the degrees of freedom are
/// `(v_x + v_y)² / (v_x²/(n_x − 1) + v_y²/(n_y − 1))` with `v = s²/n`; the p value comes from
/// statrs' Student t distribution.
///
/// Errors: [`StatsError::TooFew`] for a sample of fewer than 2 values,
/// [`StatsError::NonFiniteValue`] for a NaN or infinite value, [`StatsError::Undefined`]
/// when both samples are constant (the t statistic is 0/0 or ±∞), [`StatsError::Overflow`].
pub fn welch_t_test(x: &[f64], y: &[f64]) -> Result<WelchTest, StatsError> {
    let (mx, vx, nx) = moments(x, "Welch's t-test: x")?;
    let (my, vy, ny) = moments(y, "Welch's t-test: y")?;
    let (ex, ey) = (vx / nx, vy / ny);
    if ex + ey == 0.0 {
        return Err(StatsError::Undefined {
            what: "Welch's t-test",
            reason: "both samples are constant",
        });
    }
    let mean_difference = mx - my;
    let t = finite(mean_difference / (ex + ey).sqrt(), "Welch's t statistic")?;
    let df = finite(
        (ex + ey).powi(2) / (ex * ex / (nx - 1.0) + ey * ey / (ny - 1.0)),
        "Welch's degrees of freedom",
    )?;
    let student = StudentsT::new(0.0, 1.0, df).map_err(|_| StatsError::Undefined {
        what: "Welch's t-test",
        reason: "the degrees of freedom are not positive",
    })?;
    let p_value = (2.0 * student.sf(t.abs())).min(1.0);
    Ok(WelchTest {
        mean_difference,
        t,
        df,
        p_value,
    })
}

/// Mean, sample variance (divisor `n − 1`) and size as `f64` of at least two finite values.
fn moments(values: &[f64], what: &'static str) -> Result<(f64, f64, f64), StatsError> {
    if values.len() < 2 {
        return Err(StatsError::TooFew {
            what,
            needed: 2,
            found: values.len(),
        });
    }
    check_finite(values, what)?;
    let n = values.len() as f64;
    let mean = finite(values.iter().sum::<f64>() / n, what)?;
    let ss: f64 = values.iter().map(|v| (v - mean) * (v - mean)).sum();
    Ok((mean, finite(ss / (n - 1.0), what)?, n))
}

/// Holm–Bonferroni adjusted p values of a family of `m` p values, in the order given.
///
/// With the p values sorted ascending as `p_(1) ≤ … ≤ p_(m)`, the adjusted value of
/// `p_(i)` is `max_{j ≤ i} min(1, (m − j + 1) · p_(j))`: monotone in `p` and at most 1.
/// Rejecting the hypotheses whose adjusted p value is ≤ α controls the family-wise error
/// rate at α (Holm 1979).
///
/// Errors: [`StatsError::Empty`] for no p values, [`StatsError::InvalidPValue`] for a NaN or
/// one outside [0, 1].
pub fn holm_bonferroni(p_values: &[f64]) -> Result<Vec<f64>, StatsError> {
    if p_values.is_empty() {
        return Err(StatsError::Empty {
            what: "Holm–Bonferroni p values",
        });
    }
    if let Some((index, &value)) =
        (p_values.iter().enumerate()).find(|(_, p)| !(0.0..=1.0).contains(*p))
    {
        return Err(StatsError::InvalidPValue { index, value });
    }
    let m = p_values.len();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&a, &b| p_values[a].total_cmp(&p_values[b]));
    let mut adjusted = vec![0.0; m];
    let mut running = 0.0_f64;
    for (rank, &index) in order.iter().enumerate() {
        let scaled = ((m - rank) as f64 * p_values[index]).min(1.0);
        running = running.max(scaled);
        adjusted[index] = running;
    }
    Ok(adjusted)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holm_by_hand() {
        // m = 4. Sorted: 0.01 (×4 = 0.04), 0.02 (×3 = 0.06), 0.03 (×2 = 0.06),
        // 0.04 (×1 = 0.04 → kept monotone at 0.06). Given order: 0.03, 0.01, 0.04, 0.02.
        let adjusted = holm_bonferroni(&[0.03, 0.01, 0.04, 0.02]).expect("valid");
        let expected = [0.06, 0.04, 0.06, 0.06];
        for (a, e) in adjusted.iter().zip(expected) {
            assert!((a - e).abs() < 1e-15, "{adjusted:?}");
        }
        // Capped at 1: 0.5 × 3 = 1.5 → 1; 0.6 × 2 = 1.2 → 1; 0.9 × 1 → max(1, 0.9) = 1.
        assert_eq!(holm_bonferroni(&[0.9, 0.5, 0.6]), Ok(vec![1.0, 1.0, 1.0]));
        // One hypothesis: unchanged.
        assert_eq!(holm_bonferroni(&[0.2]), Ok(vec![0.2]));
    }

    #[test]
    fn holm_rejects_bad_families() {
        assert!(matches!(
            holm_bonferroni(&[]),
            Err(StatsError::Empty { .. })
        ));
        assert!(matches!(
            holm_bonferroni(&[0.1, f64::NAN]),
            Err(StatsError::InvalidPValue { index: 1, .. })
        ));
        assert_eq!(
            holm_bonferroni(&[1.5]),
            Err(StatsError::InvalidPValue {
                index: 0,
                value: 1.5
            })
        );
    }

    #[test]
    fn welch_by_hand_for_equal_sizes_and_variances() {
        // x = 1 2 3 4 5 (mean 3, s² = 2.5), y = 3 4 5 6 7 (mean 5, s² = 2.5):
        // v = 0.5 each, t = −2 / √1 = −2, df = 1 / (2 · 0.25 / 4) = 8.
        let w = welch_t_test(&[1.0, 2.0, 3.0, 4.0, 5.0], &[3.0, 4.0, 5.0, 6.0, 7.0]).expect("ok");
        assert_eq!(w.mean_difference, -2.0);
        assert!((w.t + 2.0).abs() < 1e-12, "{w:?}");
        assert!((w.df - 8.0).abs() < 1e-12, "{w:?}");
        // Student t, 8 df: P(|T| > 2) = 0.0805 (printed t tables: t(0.95, 8) = 1.860 and
        // t(0.975, 8) = 2.306 bracket 2, so 0.05 < p < 0.10).
        assert!(w.p_value > 0.05 && w.p_value < 0.10, "{w:?}");
    }

    #[test]
    fn welch_rejects_bad_samples() {
        assert!(matches!(
            welch_t_test(&[1.0], &[1.0, 2.0]),
            Err(StatsError::TooFew { found: 1, .. })
        ));
        assert!(matches!(
            welch_t_test(&[1.0, 2.0], &[f64::INFINITY, 2.0]),
            Err(StatsError::NonFiniteValue { index: 0, .. })
        ));
        let err = welch_t_test(&[2.0, 2.0], &[3.0, 3.0, 3.0]).expect_err("constant");
        assert_eq!(
            err.to_string(),
            "Welch's t-test is undefined: both samples are constant"
        );
    }
}
