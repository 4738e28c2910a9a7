//! Agreement between orderings: Kendall's rank correlation τ-b between two rankings (Kendall
//! 1945, "The treatment of ties in ranking problems"; as scipy's `kendalltau`, variant `b`),
//! and the bootstrap probability that several cells come out in a claimed order (e.g. the
//! paper's "dynamic > constant > random" for the mean box distance): the share of
//! stratified bootstrap resamples in which the statistic of the cells is strictly decreasing
//! in the claimed order.

use crate::bootstrap::Bootstrap;
use crate::error::check_finite;
use crate::resample::Ranked;
use crate::{Sample, Statistic, StatsError};
use serde::{Deserialize, Serialize};
use std::cmp::Ordering;

/// Kendall's τ-b between two rankings (or any two paired lists of scores):
/// `(n_c − n_d) / √((n_0 − n_1)(n_0 − n_2))`, where `n_c` and `n_d` count concordant and
/// discordant pairs, `n_0 = n(n − 1)/2`, and `n_1`, `n_2` the pairs tied in `x` and in `y`
/// (scipy `kendalltau(x, y, variant="b")`). It is 1 for the same order, −1 for the reverse.
///
/// Quadratic in the length: meant for rankings of a few conditions.
///
/// Errors: [`StatsError::LengthMismatch`], [`StatsError::TooFew`] (fewer than 2 items),
/// [`StatsError::NonFiniteValue`], and [`StatsError::Undefined`] when either list is all ties.
pub fn kendall_tau_b(x: &[f64], y: &[f64]) -> Result<f64, StatsError> {
    if x.len() != y.len() {
        return Err(StatsError::LengthMismatch {
            what: "Kendall's tau: the two rankings",
            left: x.len(),
            right: y.len(),
        });
    }
    if x.len() < 2 {
        return Err(StatsError::TooFew {
            what: "Kendall's tau",
            needed: 2,
            found: x.len(),
        });
    }
    check_finite(x, "Kendall's tau: x")?;
    check_finite(y, "Kendall's tau: y")?;
    let sign = |a: f64, b: f64| match a.partial_cmp(&b) {
        Some(Ordering::Greater) => 1_i64,
        Some(Ordering::Less) => -1,
        _ => 0,
    };
    let (mut score, mut untied_x, mut untied_y) = (0_i64, 0_u64, 0_u64);
    for i in 0..x.len() {
        for j in i + 1..x.len() {
            let (sx, sy) = (sign(x[i], x[j]), sign(y[i], y[j]));
            untied_x += u64::from(sx != 0);
            untied_y += u64::from(sy != 0);
            score += sx * sy;
        }
    }
    if untied_x == 0 || untied_y == 0 {
        return Err(StatsError::Undefined {
            what: "Kendall's tau",
            reason: "one of the rankings is all ties",
        });
    }
    Ok(score as f64 / (untied_x as f64 * untied_y as f64).sqrt())
}

/// The result of [`ordering_probability`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct OrderingProbability {
    /// The share of resamples in which the statistic strictly decreases along the claimed
    /// order.
    pub probability: f64,
    /// Whether the statistic of the samples themselves strictly decreases along it.
    pub holds_at_point: bool,
}

/// How often the claimed order of `cells` (first = claimed highest statistic) holds under the
/// stratified bootstrap: each resample draws every cell anew (runs within tasks, with
/// replacement; cell `k` on stream `k` of `config.seed`) and counts as ordered when
/// `statistic(cells[0]) > statistic(cells[1]) > …` strictly. Ties count as not ordered.
///
/// For a statistic where lower is better (the optimality gap), claim the order of the
/// values, not of the merit. `config.confidence` is not used.
///
/// Errors: [`StatsError::TooFew`] for fewer than 2 cells, [`StatsError::NoResamples`],
/// [`StatsError::InvalidConfidence`], [`StatsError::NonFiniteParameter`],
/// [`StatsError::Overflow`].
pub fn ordering_probability(
    cells: &[&Sample],
    statistic: Statistic,
    config: &Bootstrap,
) -> Result<OrderingProbability, StatsError> {
    if cells.len() < 2 {
        return Err(StatsError::TooFew {
            what: "ordering probability: cells",
            needed: 2,
            found: cells.len(),
        });
    }
    config.validate()?;
    let points = (cells.iter())
        .map(|cell| statistic.evaluate(cell))
        .collect::<Result<Vec<_>, _>>()?;
    let ranked: Vec<Ranked> = cells.iter().map(|cell| Ranked::new(cell)).collect();
    let mut draws: Vec<_> = ranked.iter().map(Ranked::draw).collect();
    let mut rngs: Vec<_> = (0..cells.len() as u64).map(|k| config.rng(k)).collect();
    let mut values = vec![0.0; cells.len()];
    let mut ordered = 0_usize;
    for _ in 0..config.resamples {
        for (k, value) in values.iter_mut().enumerate() {
            ranked[k].resample(&mut rngs[k], &mut draws[k]);
            *value = ranked[k].evaluate(statistic, &mut draws[k]);
        }
        ordered += usize::from(strictly_decreasing(&values));
    }
    Ok(OrderingProbability {
        probability: ordered as f64 / config.resamples as f64,
        holds_at_point: strictly_decreasing(&points),
    })
}

fn strictly_decreasing(values: &[f64]) -> bool {
    values.windows(2).all(|w| w[0] > w[1])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn runs(values: &[f64]) -> Sample {
        Sample::from_runs(values.to_vec()).expect("valid sample")
    }

    #[test]
    fn tau_b_of_same_reversed_and_hand_example() {
        let a = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(kendall_tau_b(&a, &a), Ok(1.0));
        assert_eq!(kendall_tau_b(&a, &[4.0, 3.0, 2.0, 1.0]), Ok(-1.0));
        // x = 1 2 3 4, y = 1 3 2 4: 6 pairs, only (2, 3) discordant → (5 − 1) / 6 = 2/3.
        let t = kendall_tau_b(&a, &[1.0, 3.0, 2.0, 4.0]).expect("ok");
        assert!((t - 2.0 / 3.0).abs() < 1e-15, "{t}");
    }

    #[test]
    fn tau_b_with_ties() {
        // x = 1 2 2 3, y = 1 2 3 3. Pairs (i, j):
        //   (0,1) x+ y+ C   (0,2) x+ y+ C   (0,3) x+ y+ C
        //   (1,2) x= y+ –   (1,3) x+ y+ C   (2,3) x+ y= –
        // n_c = 4, n_d = 0; untied in x: 5, untied in y: 5 → 4 / √25 = 0.8.
        let t = kendall_tau_b(&[1.0, 2.0, 2.0, 3.0], &[1.0, 2.0, 3.0, 3.0]).expect("ok");
        assert!((t - 0.8).abs() < 1e-15, "{t}");
        // x = 1 1 2, y = 2 1 1: (0,1) x= ; (0,2) x+ y− D ; (1,2) x+ y= .
        // n_c − n_d = −1; untied x: 2, untied y: 2 → −1 / 2.
        let t = kendall_tau_b(&[1.0, 1.0, 2.0], &[2.0, 1.0, 1.0]).expect("ok");
        assert!((t + 0.5).abs() < 1e-15, "{t}");
    }

    #[test]
    fn tau_b_errors() {
        assert!(matches!(
            kendall_tau_b(&[1.0, 2.0], &[1.0]),
            Err(StatsError::LengthMismatch {
                left: 2,
                right: 1,
                ..
            })
        ));
        assert!(matches!(
            kendall_tau_b(&[1.0], &[1.0]),
            Err(StatsError::TooFew { found: 1, .. })
        ));
        assert!(matches!(
            kendall_tau_b(&[1.0, f64::NAN], &[1.0, 2.0]),
            Err(StatsError::NonFiniteValue { index: 1, .. })
        ));
        assert!(matches!(
            kendall_tau_b(&[3.0, 3.0], &[1.0, 2.0]),
            Err(StatsError::Undefined { .. })
        ));
    }

    #[test]
    fn well_separated_cells_are_ordered_in_nearly_every_resample() {
        let high = runs(&[10.0, 11.0, 12.0, 10.5, 11.5]);
        let mid = runs(&[5.0, 6.0, 5.5, 6.5, 5.2]);
        let low = runs(&[0.0, 1.0, 0.5, 1.5, 0.2]);
        let config = Bootstrap::seeded(4);
        let right = ordering_probability(&[&high, &mid, &low], Statistic::Mean, &config);
        assert_eq!(
            right,
            Ok(OrderingProbability {
                probability: 1.0,
                holds_at_point: true
            })
        );
        let wrong = ordering_probability(&[&mid, &high, &low], Statistic::Mean, &config);
        assert_eq!(
            wrong,
            Ok(OrderingProbability {
                probability: 0.0,
                holds_at_point: false
            })
        );
    }

    #[test]
    fn overlapping_cells_are_ordered_in_some_resamples() {
        // Same spread, shifted by 0.5: the claimed order is likely but far from sure.
        let a = runs(&[1.5, 2.5, 3.5, 4.5, 2.0, 3.0]);
        let b = runs(&[1.0, 2.0, 3.0, 4.0, 1.5, 2.5]);
        let p =
            ordering_probability(&[&a, &b], Statistic::Mean, &Bootstrap::seeded(9)).expect("ok");
        assert!(p.holds_at_point);
        assert!(p.probability > 0.6 && p.probability < 0.95, "{p:?}");
        let q =
            ordering_probability(&[&b, &a], Statistic::Mean, &Bootstrap::seeded(9)).expect("ok");
        // The reverse claim: rarely true (its share is estimated from other streams, so it
        // is only roughly 1 − p).
        assert!(!q.holds_at_point);
        assert!(q.probability < 0.4, "{q:?}");
    }

    #[test]
    fn fewer_than_two_cells_is_an_error() {
        let a = runs(&[1.0]);
        assert!(matches!(
            ordering_probability(&[&a], Statistic::Mean, &Bootstrap::default()),
            Err(StatsError::TooFew { found: 1, .. })
        ));
    }
}
