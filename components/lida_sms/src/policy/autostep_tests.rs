use super::super::UpdateContext;
use super::super::testing::*;

#[test]
fn the_step_size_follows_the_normalised_correlation_of_errors() {
    let mut p = build(
        "autostep",
        None,
        &[("alpha0", 0.1), ("mu", 0.5), ("tau", 10.0)],
    );
    // δ = 1: h = 0, g = 0, v = max(0, 0) = 0, α = 0.1, h = 0.1.
    // δ = 2: g = 0.2, v = max(0.2, 0 + 0.1·0.2/10) = 0.2, α = 0.1·e^(0.5), h = 0.1(1 − α) + 2α.
    // δ = −1: g = −h, v = max(h, 0.2 + α·(h − 0.2)/10), α ← α·e^(−0.5·h/v).
    let a2 = 0.1 * 0.5_f64.exp();
    let h2 = 0.1 * (1.0 - a2) + 2.0 * a2;
    let v3 = h2.max(0.2 + a2 * (h2 - 0.2) / 10.0);
    let a3 = a2 * (-0.5 * h2 / v3).exp();
    let got = betas(p.as_mut(), &[(0, 1.0), (1, 5.0), (0, 2.0), (0, -1.0)]);
    assert_close(&got, &[0.1, 0.1, a2, a3]);
}

#[test]
fn a_step_never_overshoots() {
    // μ = 10 drives α up: e^(10·g/v) with g = v is e^10, and M = max(α, 1) brings it to 1.
    let mut p = build("autostep", None, &[("mu", 10.0)]);
    let got = betas(p.as_mut(), &[(0, 1.0), (0, 1.0), (0, 1.0)]);
    assert_close(&got, &[0.5, 1.0, 1.0]);
    // x = 2 with α = 0.5: α·x² = 2, so α = 0.5/2 = 0.25 and the step is α·x² = 1.
    let mut p = build("autostep", None, &[]);
    let mut c = ctx(0, 1.0, 0);
    c.x = 2.0;
    assert_eq!(p.rate(&c).unwrap().beta, 0.25);
}

/// One example of two inputs, x = (1.5, 1): the weights' own terms α·x² are 0.45·2.25 = 1.0125
/// and 0.45, so the per-weight normalisers are 1.0125 and 1, the summed one 1.4625.
fn two_inputs() -> [UpdateContext<'static>; 2] {
    let mut a = ctx(0, 1.0, 0);
    a.x = 1.5;
    a.x_norm_sq = 3.25;
    let mut b = ctx(1, 1.0, 0);
    b.x_norm_sq = 3.25;
    [a, b]
}

#[test]
fn one_normaliser_sums_the_example_where_the_per_weight_variant_does_not() {
    // By hand, α₀ = 0.45, δ = 1, h = v = 0 (first visit): g = 0, v = 0, α unchanged.
    // Published: M = 0.45·1.5² + 0.45·1² = 1.0125 + 0.45 = 1.4625; β = 0.45/1.4625 for both
    // (0.307 692…), so the step Σ βᵢ·xᵢ² = 1: the example's error is corrected exactly.
    // Per weight: β₀ = 0.45/1.0125 = 0.444 444…, β₁ = 0.45/max(0.45, 1) = 0.45; the step
    // Σ βᵢ·xᵢ² = 1.45 overshoots the error by 45%.
    let example = two_inputs();
    let mut summed = build("autostep", None, &[("alpha0", 0.45)]);
    assert!(summed.couples_weights());
    let got: Vec<f64> = summed
        .rate_example(&example)
        .unwrap()
        .iter()
        .map(|r| r.beta)
        .collect();
    assert_close(&got, &[0.45 / 1.4625, 0.45 / 1.4625]);
    assert_close(&[got[0] * 2.25 + got[1]], &[1.0]);
    let mut each = build("autostep_per_weight", None, &[("alpha0", 0.45)]);
    assert!(!each.couples_weights());
    assert_eq!(each.name(), "autostep_per_weight");
    let got: Vec<f64> = each
        .rate_example(&example)
        .unwrap()
        .iter()
        .map(|r| r.beta)
        .collect();
    assert_close(&got, &[0.45 / 1.0125, 0.45]);
    // A second example, δ = 0.5: h = β·δ·x = (1.5a, a) with a = 0.45/1.4625, so gᵢ = 0.5·xᵢ·hᵢ
    // > 0 and vᵢ = gᵢ (τ = 10⁴ keeps the running term below), αᵢ = a·e^(0.01·gᵢ/vᵢ) = a·e^0.01;
    // their sum 3.25·a·e^0.01 = 1.0100… binds M again, and βᵢ = a·e^0.01/M = 1/3.25.
    let a = 0.45 / 1.4625;
    let m = 3.25 * a * 0.01_f64.exp();
    assert!(m > 1.0, "{m}");
    let mut next = two_inputs();
    next[0].delta = 0.5;
    next[1].delta = 0.5;
    let got: Vec<f64> = summed
        .rate_example(&next)
        .unwrap()
        .iter()
        .map(|r| r.beta)
        .collect();
    assert_close(&got, &[1.0 / 3.25, 1.0 / 3.25]);
}

#[test]
fn with_one_input_the_two_normalisers_agree_bit_for_bit() {
    let errors = [(0, 1.0), (0, 0.5), (1, -2.0), (0, 3.0), (1, 0.25)];
    let mut a = build("autostep", None, &[("mu", 0.3)]);
    let mut b = build("autostep_per_weight", None, &[("mu", 0.3)]);
    assert_eq!(betas(a.as_mut(), &errors), betas(b.as_mut(), &errors));
}
