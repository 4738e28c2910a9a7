//! The protocol of Patterson, Neumann, White & White (*Empirical design in reinforcement
//! learning*, JMLR 2024): every policy's grid is run on the tuning seeds; each policy's setting
//! is chosen there by its mean score, per condition and (with `share`) one setting across the
//! conditions that differ only in the shared parameters; the chosen settings are then run, and
//! reported, on fresh seeds. Ties keep the first setting in grid order.

use crate::plan::{Cell, Plan};
use std::collections::BTreeMap;

/// How a setting was chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// The best setting for each condition on its own.
    PerCondition,
    /// One setting for each group of conditions that differ only in the shared parameters.
    Shared,
}

/// A policy's chosen settings.
#[derive(Clone, Debug, PartialEq)]
pub struct Choice {
    /// Index of the policy.
    pub policy: usize,
    /// How it was chosen.
    pub mode: Mode,
    /// The chosen setting for each condition.
    pub settings: Vec<usize>,
}

/// Each run's primary score, by (cell, seed).
pub type Scores = BTreeMap<(u32, u64), f64>;

/// The mean score of `cell` over `seeds` (the runs it has among them; NaN if none).
pub fn mean_over(scores: &Scores, cell: u32, seeds: &[u64]) -> f64 {
    let v: Vec<f64> = seeds
        .iter()
        .filter_map(|s| scores.get(&(cell, *s)).copied())
        .collect();
    v.iter().sum::<f64>() / v.len() as f64
}

/// The index of the best of `means` (NaN is worst; ties: the first).
fn best(means: &[f64], higher_is_better: bool) -> usize {
    let key = |m: f64| {
        if m.is_nan() {
            f64::NEG_INFINITY
        } else if higher_is_better {
            m
        } else {
            -m
        }
    };
    let mut at = 0;
    for (k, &m) in means.iter().enumerate() {
        if key(m) > key(means[at]) {
            at = k;
        }
    }
    at
}

/// The choices of every policy from the tuning runs in `scores`: per condition, then (if the
/// file shares parameters) shared.
pub fn choose(plan: &Plan, scores: &Scores) -> Vec<Choice> {
    let higher = plan.task().metric().higher_is_better;
    let cells = plan.cells();
    let mut out = Vec::new();
    for (policy, p) in plan.policies.iter().enumerate() {
        // means[c][s]: condition c, setting s, over the tuning seeds.
        let means: Vec<Vec<f64>> = (0..plan.conditions.len())
            .map(|c| {
                (0..p.settings.len())
                    .map(|s| mean_over(scores, cell_id(&cells, policy, s, c), &plan.tune))
                    .collect()
            })
            .collect();
        let per: Vec<usize> = means.iter().map(|m| best(m, higher)).collect();
        out.push(Choice {
            policy,
            mode: Mode::PerCondition,
            settings: per,
        });
        if plan.file.spec.share.is_empty() {
            continue;
        }
        let mut shared = vec![0; plan.conditions.len()];
        for group in groups(plan) {
            let pooled: Vec<f64> = (0..p.settings.len())
                .map(|s| group.iter().map(|&c| means[c][s]).sum::<f64>() / group.len() as f64)
                .collect();
            let s = best(&pooled, higher);
            group.iter().for_each(|&c| shared[c] = s);
        }
        out.push(Choice {
            policy,
            mode: Mode::Shared,
            settings: shared,
        });
    }
    out
}

/// The conditions grouped by their values other than the shared ones, in first-seen order.
pub fn groups(plan: &Plan) -> Vec<Vec<usize>> {
    let share = &plan.file.spec.share;
    let mut keyed: Vec<(Vec<(String, u64)>, Vec<usize>)> = Vec::new();
    for (c, condition) in plan.conditions.iter().enumerate() {
        let key: Vec<(String, u64)> = (condition.values.iter())
            .filter(|(k, _)| !share.contains(k))
            .map(|(k, v)| (k.clone(), v.to_bits()))
            .collect();
        match keyed.iter_mut().find(|(k, _)| *k == key) {
            Some((_, members)) => members.push(c),
            None => keyed.push((key, vec![c])),
        }
    }
    keyed.into_iter().map(|(_, members)| members).collect()
}

/// The number of the cell (policy, setting, condition).
pub fn cell_id(cells: &[Cell], policy: usize, setting: usize, condition: usize) -> u32 {
    cells
        .iter()
        .find(|c| c.policy == policy && c.setting == setting && c.condition == condition)
        .map_or(u32::MAX, |c| c.id)
}

/// The cells the choices run on the held-out seeds, each once, in cell order.
pub fn chosen_cells(plan: &Plan, choices: &[Choice]) -> Vec<Cell> {
    let cells = plan.cells();
    let mut ids: Vec<u32> = choices
        .iter()
        .flat_map(|ch| {
            let cells = &cells;
            ch.settings
                .iter()
                .enumerate()
                .map(move |(c, &s)| cell_id(cells, ch.policy, s, c))
        })
        .collect();
    ids.sort_unstable();
    ids.dedup();
    ids.into_iter().map(|id| cells[id as usize]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_best_mean_wins_and_nan_loses() {
        assert_eq!(best(&[3.0, 1.0, 1.0, f64::NAN], false), 1);
        assert_eq!(best(&[f64::NAN, 1.0, 2.0], true), 2);
        let scores = Scores::from([((0, 1), 2.0), ((0, 2), 4.0), ((1, 1), 9.0)]);
        assert_eq!(mean_over(&scores, 0, &[1, 2, 3]), 3.0);
        assert!(mean_over(&scores, 5, &[1]).is_nan());
    }
}
