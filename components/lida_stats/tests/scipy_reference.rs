//! The crate's statistics against reference values from scipy 1.17.1, numpy 2.4.6 and
//! statsmodels 0.15.0, computed once with (`pip install scipy statsmodels` in a venv):
//!
//! ```text
//! from scipy import stats; import numpy as np
//! from statsmodels.stats.multitest import multipletests
//! stats.ttest_ind(x, y, equal_var=False)        # statistic, pvalue, df
//! multipletests(p, method='holm')[1]
//! stats.kendalltau(x, y).statistic               # variant 'b'
//! stats.trim_mean(s, 0.25, axis=None); np.median(s); np.mean(s)
//! stats.mannwhitneyu(x, y, alternative='greater').statistic / (n_x * n_y)
//! ```
//!
//! The inputs are written out in each test; the numbers are scipy's, printed with `repr`.

use lida_stats::{
    Sample, holm_bonferroni, iqm, kendall_tau_b, mean, median, probability_of_improvement,
    welch_t_test,
};

fn close(actual: f64, expected: f64, tolerance: f64) {
    assert!(
        (actual - expected).abs() <= tolerance,
        "{actual} is not within {tolerance} of {expected}"
    );
}

/// x, y, and scipy's t, p and df for them.
type WelchCase<'a> = (&'a [f64], &'a [f64], f64, f64, f64);

#[test]
fn welch_matches_scipy_ttest_ind() {
    // (x, y, t, p, df) from stats.ttest_ind(x, y, equal_var=False).
    let cases: [WelchCase; 3] = [
        (
            &[1.0, 2.0, 3.0, 4.0, 5.0],
            &[3.0, 4.0, 5.0, 6.0, 7.0],
            -2.0,
            0.080_516_237_957_262_62,
            8.0,
        ),
        (
            &[19.8, 20.4, 19.6, 17.8, 18.5, 18.9, 18.3, 18.9, 19.5, 22.0],
            &[
                28.2, 26.6, 20.1, 23.3, 25.2, 22.1, 17.7, 27.6, 20.6, 13.7, 23.2, 17.5, 20.6, 18.0,
                23.9, 21.6, 24.3, 20.4, 24.0, 13.2,
            ],
            -2.219_240_915_823_623_3,
            0.035_972_271_029_796_92,
            24.496_223_124_201_244,
        ),
        (
            &[0.1, 0.35, 0.2, 0.15],
            &[0.9, 1.4, 0.3, 2.2, 1.1, 0.8],
            -3.419_514_700_737_251_7,
            0.016_618_890_326_798_075,
            5.415_839_968_899_601_5,
        ),
    ];
    for (x, y, t, p, df) in cases {
        let w = welch_t_test(x, y).expect("valid samples");
        close(w.t, t, 1e-12);
        close(w.df, df, 1e-9);
        // statrs' incomplete beta is accurate to ~1e-12 relative here.
        close(w.p_value, p, 1e-10);
        // Swapping the samples flips t and keeps p.
        let swapped = welch_t_test(y, x).expect("valid samples");
        close(swapped.t, -t, 1e-12);
        close(swapped.p_value, p, 1e-10);
    }
}

#[test]
fn holm_matches_statsmodels_multipletests() {
    let cases: [(&[f64], &[f64]); 2] = [
        (
            &[0.01, 0.04, 0.03, 0.005, 0.2, 0.5],
            &[0.05, 0.12, 0.12, 0.03, 0.4, 0.5],
        ),
        (
            &[0.02, 0.021, 0.9, 0.001, 0.03],
            &[0.08, 0.08, 0.9, 0.005, 0.08],
        ),
    ];
    for (p, expected) in cases {
        let adjusted = holm_bonferroni(p).expect("valid p values");
        for (a, e) in adjusted.iter().zip(expected) {
            close(*a, *e, 1e-15);
        }
    }
}

#[test]
fn kendall_tau_b_matches_scipy_kendalltau() {
    let cases: [(&[f64], &[f64], f64); 3] = [
        (
            &[1.0, 2.0, 2.0, 3.0],
            &[1.0, 2.0, 3.0, 3.0],
            0.799_999_999_999_999_9,
        ),
        (
            &[1.0, 1.0, 2.0],
            &[2.0, 1.0, 1.0],
            -0.499_999_999_999_999_94,
        ),
        (
            &[3.0, 1.0, 4.0, 1.0, 5.0, 9.0, 2.0, 6.0],
            &[2.0, 7.0, 1.0, 8.0, 2.0, 8.0, 1.0, 8.0],
            0.160_514_470_781_025_63,
        ),
    ];
    for (x, y, tau) in cases {
        close(kendall_tau_b(x, y).expect("valid rankings"), tau, 1e-12);
    }
}

#[test]
fn point_estimates_match_scipy_and_numpy() {
    let s = [
        12.0, 3.0, 7.0, 7.0, 1.0, 9.0, 15.0, 4.0, 4.0, 8.0, 2.0, 11.0, 6.0,
    ];
    let s = Sample::from_runs(s.to_vec()).expect("valid");
    close(iqm(&s), 6.428_571_428_571_429, 1e-12);
    close(median(&s), 7.0, 0.0);
    close(mean(&s), 6.846_153_846_153_846, 1e-12);
    // rliable's layout is runs × tasks; here one list per task (the matrix's columns):
    // [[1.5, 0.2], [3.0, 0.9], [2.2, 0.1], [0.7, 0.4], [2.9, 1.7]].
    let m = Sample::new(vec![
        vec![1.5, 3.0, 2.2, 0.7, 2.9],
        vec![0.2, 0.9, 0.1, 0.4, 1.7],
    ])
    .expect("valid");
    close(iqm(&m), 1.233_333_333_333_333_4, 1e-12);
    close(median(&m), 1.2, 1e-15);
}

#[test]
fn probability_of_improvement_matches_scipy_mannwhitneyu() {
    // X (4 runs × 2 tasks) = [[1, .5], [2, .5], [2, .7], [5, .1]],
    // Y (3 runs × 2 tasks) = [[2, .5], [1, .6], [3, .4]]: per task 0.541666… and 0.5.
    let x = Sample::new(vec![vec![1.0, 2.0, 2.0, 5.0], vec![0.5, 0.5, 0.7, 0.1]]).expect("ok");
    let y = Sample::new(vec![vec![2.0, 1.0, 3.0], vec![0.5, 0.6, 0.4]]).expect("ok");
    close(
        probability_of_improvement(&x, &y).expect("same tasks"),
        0.520_833_333_333_333_3,
        1e-15,
    );
}
