//! Splitting a sweep into shards: `--shard i/N` runs the (cell, seed) pairs whose index is `i`
//! modulo `N`. The pairs are numbered in the grid's order, cell after cell and, within a cell,
//! in the order of the sweep file's seeds: pair `k` is cell `k / seeds` with seed number
//! `k % seeds`. Every pair is in exactly one of the `N` shards, whatever else runs, so any
//! scheduler can run the shards and `lida sweep merge` joins their databases.

use std::fmt;
use std::str::FromStr;

/// One of `count` shards of a sweep: the pairs whose index modulo `count` is `index`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// This shard's number, from 0.
    pub index: u64,
    /// How many shards there are.
    pub count: u64,
}

impl Shard {
    /// The whole sweep: one shard.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Whether pair number `pair` (see the module docs) belongs to this shard.
    pub fn holds(&self, pair: u64) -> bool {
        pair % self.count == self.index
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl FromStr for Shard {
    type Err = String;

    /// `i/N` with `0 <= i < N` (a Slurm array `--array=0-2` gives `$SLURM_ARRAY_TASK_ID/3`).
    fn from_str(text: &str) -> Result<Self, String> {
        let bad = |why: &str| format!("`{text}`: {why}; a shard is `i/N` with 0 <= i < N");
        let (i, n) = text.split_once('/').ok_or_else(|| bad("no `/`"))?;
        let index: u64 = i.trim().parse().map_err(|_| bad("i is not a number"))?;
        let count: u64 = n.trim().parse().map_err(|_| bad("N is not a number"))?;
        if count == 0 {
            return Err(bad("N is 0"));
        }
        if index >= count {
            return Err(bad("i is not below N"));
        }
        Ok(Self { index, count })
    }
}

/// The (cell number, seed) pairs of `shard`, in order, of a grid of `cells` cells run with
/// `seeds`.
pub fn pairs(cells: u32, seeds: &[u64], shard: Shard) -> Vec<(u32, u64)> {
    let per_cell = seeds.len() as u64;
    (0..cells)
        .flat_map(|cell| seeds.iter().map(move |&seed| (cell, seed)))
        .enumerate()
        .filter(|(k, _)| per_cell > 0 && shard.holds(*k as u64))
        .map(|(_, pair)| pair)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeSet;

    #[test]
    fn a_shard_parses_from_i_over_n_and_refuses_the_rest() {
        assert_eq!("2/3".parse(), Ok(Shard { index: 2, count: 3 }));
        assert_eq!("0/1".parse::<Shard>().unwrap(), Shard::ALL);
        assert_eq!(Shard { index: 1, count: 4 }.to_string(), "1/4");
        for (bad, why) in [
            ("3/3", "not below N"),
            ("1/0", "N is 0"),
            ("1", "no `/`"),
            ("a/3", "i is not"),
            ("1/-3", "N is not"),
        ] {
            let e = bad.parse::<Shard>().unwrap_err();
            assert!(e.contains(why) && e.contains(bad), "{bad}: {e}");
        }
    }

    #[test]
    fn the_shards_split_the_pairs_in_grid_order_without_overlap() {
        let seeds = [7, 3, 9, 1];
        let all = pairs(5, &seeds, Shard::ALL);
        assert_eq!(all.len(), 20);
        assert_eq!(&all[..5], [(0, 7), (0, 3), (0, 9), (0, 1), (1, 7)]);
        let shards: Vec<Vec<(u32, u64)>> = (0..3)
            .map(|index| pairs(5, &seeds, Shard { index, count: 3 }))
            .collect();
        assert_eq!(shards[1][..2], [(0, 3), (1, 7)]);
        assert_eq!(shards.iter().map(Vec::len).collect::<Vec<_>>(), [7, 7, 6]);
        let joined: BTreeSet<_> = shards.iter().flatten().copied().collect();
        assert_eq!(joined.len(), 20, "no pair in two shards");
        assert_eq!(joined, all.iter().copied().collect());
    }
}
