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

/// The measures of one FSM's `updates` (in trace order), at lags 1..=`lags`.
pub fn measure<'a>(updates: impl IntoIterator<Item = &'a Update>, lags: usize) -> FsmSigns {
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
    }
}

/// The measures of every FSM of one run's `updates`, by FSM name.
pub fn measure_run(updates: &[Update], lags: usize) -> BTreeMap<String, FsmSigns> {
    let mut by_fsm: BTreeMap<&str, Vec<&Update>> = BTreeMap::new();
    for u in updates {
        by_fsm.entry(u.fsm.as_str()).or_default().push(u);
    }
    by_fsm
        .into_iter()
        .map(|(fsm, us)| (fsm.to_owned(), measure(us, lags)))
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
