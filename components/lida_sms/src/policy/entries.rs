//! Per-entry state of a policy: one value per Q entry (state, command) of its FSM, created at
//! the entry's first update from the policy's initial value.

use super::EntryKey;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One `T` per entry that has been updated, in entry order (so snapshots are deterministic).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Entries<T> {
    map: BTreeMap<EntryKey, T>,
}

impl<T> Default for Entries<T> {
    fn default() -> Self {
        Self {
            map: BTreeMap::new(),
        }
    }
}

impl<T> Entries<T> {
    /// The value of `entry`, created by `init` at its first use.
    #[inline]
    pub fn get_or(&mut self, entry: EntryKey, init: impl FnOnce() -> T) -> &mut T {
        self.map.entry(entry).or_insert_with(init)
    }

    /// The value of `entry`, if it has one.
    pub fn get(&self, entry: EntryKey) -> Option<&T> {
        self.map.get(&entry)
    }

    /// Number of entries with a value.
    pub fn len(&self) -> usize {
        self.map.len()
    }

    /// Whether no entry has a value yet.
    pub fn is_empty(&self) -> bool {
        self.map.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_start_at_init_and_round_trip_through_json() {
        let mut e: Entries<f64> = Entries::default();
        *e.get_or(7, || 1.0) += 1.0;
        assert_eq!(*e.get_or(7, || 5.0), 2.0, "init only at first use");
        assert_eq!(*e.get_or(3, || 5.0), 5.0);
        let json = serde_json::to_value(&e).unwrap();
        assert_eq!(json, serde_json::json!({"3": 5.0, "7": 2.0}));
        let back: Entries<f64> = serde_json::from_value(json).unwrap();
        assert_eq!(back, e);
        assert_eq!((back.len(), back.get(9)), (2, None));
    }
}
