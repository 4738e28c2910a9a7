//! The boolean array of Sensory Memory and the names of its bits.
//!
//! Bit order is fixed by the world's sensor list: for sensor `i` (in declaration order) bit
//! `2i` is `<name>.near` and bit `2i+1` is `<name>.far`; then come `bump` and `stuck`.

use serde::{Deserialize, Serialize};

/// A set of up to 64 boolean features, addressed by index.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(transparent)]
pub struct BitSet(pub u64);

impl BitSet {
    /// The empty set.
    pub const EMPTY: BitSet = BitSet(0);

    /// Whether bit `index` is set.
    #[inline]
    pub fn get(self, index: usize) -> bool {
        index < 64 && (self.0 >> index) & 1 == 1
    }

    /// Sets bit `index` to `value`.
    #[inline]
    pub fn set(&mut self, index: usize, value: bool) {
        if value {
            self.0 |= 1 << index;
        } else {
            self.0 &= !(1 << index);
        }
    }

    /// Whether any bit of `mask` is set in `self`.
    #[inline]
    pub fn any_of(self, mask: BitSet) -> bool {
        self.0 & mask.0 != 0
    }

    /// Whether every bit of `mask` is set in `self`.
    #[inline]
    pub fn all_of(self, mask: BitSet) -> bool {
        self.0 & mask.0 == mask.0
    }

    /// Number of set bits.
    #[inline]
    pub fn count(self) -> u32 {
        self.0.count_ones()
    }
}

/// The most sensors a layout can hold (two bits each, plus bump and stuck, in 64 bits).
pub const MAX_SENSORS: usize = 31;

/// Names of the bits of a sensory frame, derived from the world's sensor names.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct BitLayout {
    names: Vec<String>,
    sensors: usize,
}

impl BitLayout {
    /// Builds the layout for distance sensors named `sensor_names` (at most [`MAX_SENSORS`]).
    pub fn from_sensor_names<S: AsRef<str>>(sensor_names: &[S]) -> Self {
        let mut names = Vec::with_capacity(sensor_names.len() * 2 + 2);
        for name in sensor_names {
            names.push(format!("{}.near", name.as_ref()));
            names.push(format!("{}.far", name.as_ref()));
        }
        names.push("bump".to_owned());
        names.push("stuck".to_owned());
        Self {
            names,
            sensors: sensor_names.len(),
        }
    }

    /// Number of distance sensors.
    pub fn sensors(&self) -> usize {
        self.sensors
    }

    /// Index of `<sensor i>.near`.
    pub fn near(&self, sensor: usize) -> usize {
        2 * sensor
    }

    /// Index of `<sensor i>.far`.
    pub fn far(&self, sensor: usize) -> usize {
        2 * sensor + 1
    }

    /// Index of the bump bit.
    pub fn bump(&self) -> usize {
        2 * self.sensors
    }

    /// Index of the stuck bit.
    pub fn stuck(&self) -> usize {
        2 * self.sensors + 1
    }

    /// Number of bits.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Whether the layout has no bits (never: bump and stuck are always there).
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// All bit names in index order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Index of the bit called `name`.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// The names of the bits set in `bits`.
    pub fn describe(&self, bits: BitSet) -> Vec<&str> {
        (0..self.len())
            .filter(|&i| bits.get(i))
            .map(|i| self.names[i].as_str())
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_names_follow_sensor_order() {
        let layout = BitLayout::from_sensor_names(&["a", "b"]);
        assert_eq!(
            layout.names(),
            ["a.near", "a.far", "b.near", "b.far", "bump", "stuck"]
        );
        assert_eq!(layout.index_of("b.far"), Some(3));
        assert_eq!(layout.stuck(), 5);
        let mut bits = BitSet::EMPTY;
        bits.set(layout.bump(), true);
        bits.set(1, true);
        assert_eq!(layout.describe(bits), ["a.far", "bump"]);
        bits.set(1, false);
        assert_eq!(bits.count(), 1);
    }
}
