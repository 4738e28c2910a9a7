//! Sign measures of the errors an FSM's learning-rate policy is asked about, from one run's
//! reward-update trace, as defined in docs/findings.md ("Sign measures of the errors"):
//! - the sequence: the FSM's errors δ in update order across the run's trials, δ = 0 dropped,
//!   sₖ = sign(δₖ);
//! - pairs: pooled, every consecutive pair of the FSM's sequence; within an entry, every
//!   consecutive pair of one (state, command) entry's subsequence, all entries' pairs pooled;
//! - P(same) = pairs with equal signs / pairs; r₁ = Pearson's correlation over the pairs
//!   (missing when either member is constant); both also at lags k > 1 (pairs k apart);
//! - t's drift per update = (n − 2s after the last update) / updates, n and s of the paper's
//!   rule (FSM-wide, no decay), every update counted (δ = 0 adds 0).
//!
//! Against independent signs, per entry e with nₑ errors of which a fraction p̂ₑ is positive
//! ([`EntryNulls`]); each entry's term weighted by its pairs nₑ − 1, as the observed
//! within-entry P(same) pools them:
//! - the independent-signs expectation p̂ₑ² + (1 − p̂ₑ)²;
//! - the within-entry shuffle: the mean P(same) when each entry's signs are permuted (exactly
//!   [kₑ(kₑ − 1) + (nₑ − kₑ)(nₑ − kₑ − 1)] / [nₑ(nₑ − 1)], kₑ positives), and the fraction of
//!   seeded shuffles whose pooled within-entry P(same) reaches the observed one (a one-sided
//!   permutation p-value);
//! - the lag-1 correlation demeaned per entry: rₑ = Σₖ (aₖ − āₑ)(aₖ₊₁ − āₑ) / Σₖ (aₖ − āₑ)²
//!   over the entry's signs, averaged over entries with weights nₑ (entries with one sign
//!   only, or fewer than 3 errors, have no rₑ). Unlike Pearson's r over the pooled pairs, it
//!   does not read differences of bias between entries as correlation in time.

use std::collections::BTreeMap;

/// One update of a trace, as far as the measures need it.
#[derive(Clone, Debug, PartialEq, serde::Deserialize)]
pub struct Update {
    /// The FSM that made it.
    pub fsm: String,
    /// The entry's state.
    pub state: u64,
    /// The entry's command.
    pub command: String,
    /// The error δ = r + γ·max_next_q − q_before.
    pub delta: f64,
}

/// Sums over pairs (a, b) of signs, for P(same) and Pearson's r.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pairs {
    /// Pairs counted.
    pub count: u64,
    /// Pairs with a = b.
    pub same: u64,
    sa: f64,
    sb: f64,
    saa: f64,
    sbb: f64,
    sab: f64,
}

impl Pairs {
    /// Counts the pair (a, b) of signs (±1).
    pub fn add(&mut self, a: i8, b: i8) {
        let (x, y) = (f64::from(a), f64::from(b));
        self.count += 1;
        self.same += u64::from(a == b);
        self.sa += x;
        self.sb += y;
        self.saa += x * x;
        self.sbb += y * y;
        self.sab += x * y;
    }

    /// Counts every pair `lag` apart in `signs`.
    pub fn add_lagged(&mut self, signs: &[i8], lag: usize) {
        for w in signs.windows(lag + 1) {
            self.add(w[0], w[lag]);
        }
    }

    /// P(same); `None` without pairs.
    pub fn p_same(&self) -> Option<f64> {
        (self.count > 0).then(|| self.same as f64 / self.count as f64)
    }

    /// Pearson's r over the pairs; `None` without pairs or when a member is constant.
    pub fn r(&self) -> Option<f64> {
        let n = self.count as f64;
        let cov = self.sab - self.sa * self.sb / n;
        let va = self.saa - self.sa * self.sa / n;
        let vb = self.sbb - self.sb * self.sb / n;
        (self.count > 0 && va > 1e-12 && vb > 1e-12).then(|| cov / (va * vb).sqrt())
    }
}

/// The measures of one FSM in one run.
#[derive(Clone, Debug, PartialEq)]
pub struct FsmSigns {
    /// Updates (δ = 0 included).
    pub updates: usize,
    /// Errors (δ ≠ 0).
    pub errors: usize,
    /// Pooled pairs at lags 1..=`lags` (index 0 is lag 1).
    pub pooled: Vec<Pairs>,
    /// Within-entry pairs at lags 1..=`lags`.
    pub entry: Vec<Pairs>,
    /// t = n − 2s after each update.
    pub t: Vec<f64>,
    /// The within-entry nulls of independent signs.
    pub nulls: EntryNulls,
}

/// Shuffles per run for the permutation p-value.
pub const SHUFFLES: usize = 200;

/// The within-entry measures against independent signs (see the module's doc).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EntryNulls {
    /// Σₑ (nₑ − 1)·(p̂ₑ² + (1 − p̂ₑ)²) / Σₑ (nₑ − 1); `None` without pairs.
    pub independent: Option<f64>,
    /// The exact mean of the within-entry shuffle's P(same); `None` without pairs.
    pub shuffle: Option<f64>,
    /// The fraction of [`SHUFFLES`] seeded shuffles with P(same) ≥ the observed; `None`
    /// without pairs.
    pub shuffle_p: Option<f64>,
    /// The lag-1 correlation demeaned per entry, visit-weighted; `None` if no entry has one.
    pub r1_demeaned: Option<f64>,
}

impl EntryNulls {
    /// The nulls of the entries' sign sequences `entries`, shuffled from `seed`.
    pub fn of(entries: &[&[i8]], seed: u64) -> Self {
        let mut pairs = 0.0;
        let (mut independent, mut shuffle, mut same) = (0.0, 0.0, 0.0);
        let (mut r_sum, mut r_weight) = (0.0, 0.0);
        for e in entries.iter().filter(|e| e.len() >= 2) {
            let n = e.len() as f64;
            let k = e.iter().filter(|&&x| x > 0).count() as f64;
            let p = k / n;
            independent += (n - 1.0) * (p * p + (1.0 - p) * (1.0 - p));
            shuffle += (k * (k - 1.0) + (n - k) * (n - k - 1.0)) / n;
            same += e.windows(2).filter(|w| w[0] == w[1]).count() as f64;
            pairs += n - 1.0;
            if let Some(r) = demeaned_r1(e) {
                r_sum += n * r;
                r_weight += n;
            }
        }
        if pairs == 0.0 {
            return Self::default();
        }
        Self {
            independent: Some(independent / pairs),
            shuffle: Some(shuffle / pairs),
            shuffle_p: Some(shuffle_p(entries, same, seed)),
            r1_demeaned: (r_weight > 0.0).then(|| r_sum / r_weight),
        }
    }
}

/// rₑ of one entry's signs: `None` with fewer than 3 or with one sign only.
pub fn demeaned_r1(signs: &[i8]) -> Option<f64> {
    if signs.len() < 3 {
        return None;
    }
    let m = signs.iter().map(|&x| f64::from(x)).sum::<f64>() / signs.len() as f64;
    let d: Vec<f64> = signs.iter().map(|&x| f64::from(x) - m).collect();
    let var: f64 = d.iter().map(|x| x * x).sum();
    let cov: f64 = d.windows(2).map(|w| w[0] * w[1]).sum();
    (var > 1e-12).then(|| cov / var)
}

/// The fraction of [`SHUFFLES`] shuffles (each entry's signs permuted, seeded) whose pairs of
/// equal signs reach `observed`.
fn shuffle_p(entries: &[&[i8]], observed: f64, seed: u64) -> f64 {
    use rand::SeedableRng;
    use rand::seq::SliceRandom;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut copies: Vec<Vec<i8>> = entries.iter().map(|e| e.to_vec()).collect();
    let mut reached = 0;
    for _ in 0..SHUFFLES {
        let mut same = 0;
        for c in copies.iter_mut() {
            c.shuffle(&mut rng);
            same += c.windows(2).filter(|w| w[0] == w[1]).count();
        }
        reached += usize::from(same as f64 >= observed);
    }
    reached as f64 / SHUFFLES as f64
}

impl FsmSigns {
    /// t's drift per update; `None` without updates.
    pub fn drift(&self) -> Option<f64> {
        Some(*self.t.last()? / self.updates as f64)
    }
}

fn sign(delta: f64) -> Option<i8> {
    if delta > 0.0 {
        Some(1)
    } else if delta < 0.0 {
        Some(-1)
    } else {
        None
    }
}

/// The measures of one FSM's `updates` (in trace order), at lags 1..=`lags` (the shuffles
/// seeded by 0).
pub fn measure<'a>(updates: impl IntoIterator<Item = &'a Update>, lags: usize) -> FsmSigns {
    measure_seeded(updates, lags, 0)
}

/// [`measure`], the shuffles seeded by `seed`.
pub fn measure_seeded<'a>(
    updates: impl IntoIterator<Item = &'a Update>,
    lags: usize,
    seed: u64,
) -> FsmSigns {
    let mut signs: Vec<i8> = Vec::new();
    let mut per_entry: BTreeMap<(u64, &str), Vec<i8>> = BTreeMap::new();
    let mut t = Vec::new();
    let (mut n, mut s) = (0.0, 0.0);
    for u in updates {
        if let Some(x) = sign(u.delta) {
            if signs.last().is_some_and(|&last| last != x) {
                s += 1.0;
            }
            n += 1.0;
            signs.push(x);
            per_entry
                .entry((u.state, u.command.as_str()))
                .or_default()
                .push(x);
        }
        t.push(n - 2.0 * s);
    }
    let lagged = |lag: usize, seqs: &mut dyn Iterator<Item = &Vec<i8>>| {
        let mut p = Pairs::default();
        seqs.for_each(|q| p.add_lagged(q, lag));
        p
    };
    FsmSigns {
        updates: t.len(),
        errors: signs.len(),
        pooled: (1..=lags)
            .map(|k| lagged(k, &mut std::iter::once(&signs)))
            .collect(),
        entry: (1..=lags)
            .map(|k| lagged(k, &mut per_entry.values()))
            .collect(),
        t,
        nulls: EntryNulls::of(
            &per_entry.values().map(Vec::as_slice).collect::<Vec<_>>(),
            seed,
        ),
    }
}

/// The measures of every FSM of one run's `updates`, by FSM name (the shuffles seeded by 0).
pub fn measure_run(updates: &[Update], lags: usize) -> BTreeMap<String, FsmSigns> {
    let mut by_fsm: BTreeMap<&str, Vec<&Update>> = BTreeMap::new();
    for u in updates {
        by_fsm.entry(u.fsm.as_str()).or_default().push(u);
    }
    by_fsm
        .into_iter()
        .map(|(fsm, us)| (fsm.to_owned(), measure_seeded(us, lags, 0)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn up(state: u64, command: &str, delta: f64) -> Update {
        Update {
            fsm: "pusher".into(),
            state,
            command: command.into(),
            delta,
        }
    }

    #[test]
    fn pooled_and_entry_pairs_by_hand() {
        // Entries A = (0, f), B = (1, f). Signs in order: A+ B− A+ B0 A− B−.
        let us = [
            up(0, "f", 1.0),
            up(1, "f", -2.0),
            up(0, "f", 0.5),
            up(1, "f", 0.0),
            up(0, "f", -0.1),
            up(1, "f", -3.0),
        ];
        let m = measure(&us, 2);
        assert_eq!((m.updates, m.errors), (6, 5));
        // Pooled signs + − + − −: lag-1 pairs (+−)(−+)(+−)(−−): 1 of 4 same.
        assert_eq!(m.pooled[0].p_same(), Some(0.25));
        // Lag 2: (+,+)(−,−)(+,−): 2 of 3 same.
        assert_eq!(m.pooled[1].p_same(), Some(2.0 / 3.0));
        // A: + + −, B: − −: lag-1 pairs (++)(+−)(−−): 2 of 3 same.
        assert_eq!(m.entry[0].p_same(), Some(2.0 / 3.0));
        // t after each update: 1, 0, −1, −1 (δ = 0), −2, −1; drift −1/6.
        assert_eq!(m.t, vec![1.0, 0.0, -1.0, -1.0, -2.0, -1.0]);
        assert_eq!(m.drift(), Some(-1.0 / 6.0));
    }

    #[test]
    fn pearson_r_by_hand() {
        // Pairs (+,−) (−,+) (+,−) (−,−): a = [1,−1,1,−1], b = [−1,1,−1,−1].
        // ā = 0, b̄ = −0.5; cov = Σab − n·ā·b̄ = −1−1−1+1 = −2; va = 4; vb = 4 − 4·0.25 = 3.
        let mut p = Pairs::default();
        p.add_lagged(&[1, -1, 1, -1, -1], 1);
        let want = -2.0 / (4.0_f64 * 3.0).sqrt();
        assert!((p.r().unwrap() - want).abs() < 1e-12);
        // A constant member has no correlation.
        let mut c = Pairs::default();
        c.add_lagged(&[1, 1, 1], 1);
        assert_eq!((c.p_same(), c.r()), (Some(1.0), None));
        assert_eq!(Pairs::default().p_same(), None);
    }

    #[test]
    fn nulls_by_hand() {
        // A: + + + −  (n 4, k 3, p̂ ¾): independent ⅝; shuffle (3·2 + 0)/(4·3) = ½; pairs 3.
        // B: − − +    (n 3, k 1, p̂ ⅓): independent 5/9; shuffle (0 + 2·1)/(3·2) = ⅓; pairs 2.
        let (a, b): (&[i8], &[i8]) = (&[1, 1, 1, -1], &[-1, -1, 1]);
        let nulls = EntryNulls::of(&[a, b], 7);
        let close = |x: Option<f64>, w: f64| assert!((x.unwrap() - w).abs() < 1e-12, "{x:?} {w}");
        close(nulls.independent, (3.0 * 0.625 + 2.0 * 5.0 / 9.0) / 5.0);
        close(nulls.shuffle, (3.0 * 0.5 + 2.0 / 3.0) / 5.0);
        // A demeaned (ā = ½): d = ½ ½ ½ −3/2; Σd² = 3; Σ dₖdₖ₊₁ = ¼ + ¼ − ¾ = −¼: r = −1/12.
        // B (ā = −⅓): d = −⅔ −⅔ 4/3; Σd² = 8/3; Σ dd = 4/9 − 8/9 = −4/9: r = −1/6.
        close(demeaned_r1(a), -1.0 / 12.0);
        close(demeaned_r1(b), -1.0 / 6.0);
        close(
            nulls.r1_demeaned,
            (4.0 * (-1.0 / 12.0) + 3.0 * (-1.0 / 6.0)) / 7.0,
        );
        // Observed same pairs: A 2, B 1 = 3 of 5; a shuffle of A gives 2 same pairs unless
        // the − is inside (1), B gives 1 unless the + is in the middle (0): the p-value is a
        // fraction in (0, 1).
        let p = nulls.shuffle_p.unwrap();
        assert!(p > 0.0 && p < 1.0, "{p}");
        assert_eq!(EntryNulls::of(&[a, b], 7), nulls, "seeded");
        assert_eq!(EntryNulls::of(&[&[1]], 7), EntryNulls::default());
    }

    #[test]
    fn per_entry_bias_is_not_correlation_in_time() {
        // Two entries, each of independent signs with its own bias (+ 95%, − 95%), interleaved:
        // the pooled-pairs r reads the bias difference as correlation, the demeaned one not.
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut us = Vec::new();
        for _ in 0..4000 {
            for (state, bias) in [(0, 0.95), (1, 0.05)] {
                let d = if rng.random::<f64>() < bias {
                    1.0
                } else {
                    -1.0
                };
                us.push(up(state, "f", d));
            }
        }
        let m = measure(&us, 1);
        assert!(m.entry[0].r().unwrap() > 0.7, "{:?}", m.entry[0].r());
        assert!(m.nulls.r1_demeaned.unwrap().abs() < 0.05, "{:?}", m.nulls);
        let (obs, ind) = (m.entry[0].p_same().unwrap(), m.nulls.independent.unwrap());
        assert!((obs - ind).abs() < 0.02, "{obs} vs {ind}");
    }

    #[test]
    fn runs_split_by_fsm() {
        let mut us = vec![up(0, "f", 1.0), up(0, "f", 1.0)];
        us.push(Update {
            fsm: "finder".into(),
            ..up(0, "f", -1.0)
        });
        let m = measure_run(&us, 1);
        assert_eq!(m["pusher"].pooled[0].p_same(), Some(1.0));
        assert_eq!(m["finder"].errors, 1);
        assert_eq!(m["finder"].pooled[0].count, 0);
    }
}
