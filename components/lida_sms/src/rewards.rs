//! The rewards database of one FSM: Q(x, m) over its states × commands, and the update of
//! eq. (1): Q(x, m) ← Q(x, m) + β (r + γ E(y) − Q(x, m)), E(y) = max over m of Q(y, m).

use serde::{Deserialize, Serialize};

/// A dense table of rewards, `states × commands`, row-major.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct QTable {
    states: usize,
    commands: usize,
    values: Vec<f64>,
}

/// What one update did (the fields of the reward-update trace).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QStep {
    /// Q(x, m) before.
    pub q_before: f64,
    /// E(y).
    pub max_next_q: f64,
    /// r + γE(y) − Q(x, m).
    pub delta: f64,
    /// Q(x, m) after.
    pub q_after: f64,
}

impl QTable {
    /// A table with every entry `initial`.
    pub fn new(states: usize, commands: usize, initial: f64) -> Self {
        Self {
            states,
            commands,
            values: vec![initial; states * commands],
        }
    }

    /// Number of states.
    pub fn states(&self) -> usize {
        self.states
    }

    /// Number of commands.
    pub fn commands(&self) -> usize {
        self.commands
    }

    /// Q(state, command).
    #[inline]
    pub fn get(&self, state: usize, command: usize) -> f64 {
        self.values[state * self.commands + command]
    }

    /// Sets Q(state, command).
    #[inline]
    pub fn set(&mut self, state: usize, command: usize, value: f64) {
        self.values[state * self.commands + command] = value;
    }

    /// The row of `state`.
    #[inline]
    pub fn row(&self, state: usize) -> &[f64] {
        &self.values[state * self.commands..(state + 1) * self.commands]
    }

    /// E(state): the largest Q over commands.
    #[inline]
    pub fn max(&self, state: usize) -> f64 {
        self.row(state)
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// The reward error of (x, m) given immediate reward `r` and next state `y`, without
    /// applying it: (Q(x, m), E(y), r + γE(y) − Q(x, m)).
    #[inline]
    pub fn error(&self, x: usize, m: usize, r: f64, y: usize, gamma: f64) -> (f64, f64, f64) {
        let q = self.get(x, m);
        let e = self.max(y);
        (q, e, r + gamma * e - q)
    }

    /// Applies eq. (1) with learning rate `beta` and returns what it did.
    pub fn update(&mut self, x: usize, m: usize, r: f64, y: usize, gamma: f64, beta: f64) -> QStep {
        let (q_before, max_next_q, delta) = self.error(x, m, r, y, gamma);
        let q_after = q_before + beta * delta;
        self.set(x, m, q_after);
        QStep {
            q_before,
            max_next_q,
            delta,
            q_after,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn update_follows_equation_one() {
        let mut q = QTable::new(2, 3, 0.0);
        q.set(1, 0, 2.0);
        q.set(1, 2, 4.0);
        q.set(0, 1, 1.0);
        // r = 1, γ = 0.9, E(1) = 4: target 4.6, error 3.6, β = 0.5 → 1 + 1.8 = 2.8
        let step = q.update(0, 1, 1.0, 1, 0.9, 0.5);
        assert_eq!(step.q_before, 1.0);
        assert_eq!(step.max_next_q, 4.0);
        assert!((step.delta - 3.6).abs() < 1e-12);
        assert!((step.q_after - 2.8).abs() < 1e-12);
        assert_eq!(q.get(0, 1), step.q_after);
        // Self-loop: the next state is the state being updated, E uses the old value.
        let step = q.update(1, 0, -3.0, 1, 0.9, 0.1);
        assert!((step.delta - (-3.0 + 0.9 * 4.0 - 2.0)).abs() < 1e-12);
        assert!((q.get(1, 0) - (2.0 + 0.1 * -1.4)).abs() < 1e-12);
    }
}
