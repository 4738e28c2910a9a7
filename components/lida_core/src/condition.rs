//! Conditions over named features, compiled to bit masks once so that evaluating one in the
//! cognitive cycle is a handful of integer operations.
//!
//! Features are PAM nodes (one per sensory bit, named as in [`crate::BitLayout`]) and node
//! structures built by structure-building codelets (named in the agent config).

use crate::config::Condition;
use crate::{BitLayout, BitSet};

/// The names a condition may use: nodes, and optionally structures.
#[derive(Clone, Copy, Debug)]
pub struct FeatureNames<'a> {
    /// Node (bit) names.
    pub nodes: &'a BitLayout,
    /// Structure names; empty where structures are not allowed.
    pub structures: &'a [String],
}

impl FeatureNames<'_> {
    /// Resolves `name` as a node or a structure.
    fn resolve(&self, name: &str) -> Option<Feature> {
        if let Some(i) = self.nodes.index_of(name) {
            return Some(Feature::Node(i));
        }
        self.structures
            .iter()
            .position(|s| s == name)
            .map(Feature::Structure)
    }

    /// Every name that could be used, for "did you mean" suggestions.
    pub fn all(&self) -> impl Iterator<Item = &str> {
        self.nodes
            .names()
            .iter()
            .chain(self.structures.iter())
            .map(String::as_str)
    }
}

enum Feature {
    Node(usize),
    Structure(usize),
}

/// A pair of masks: one over nodes, one over structures.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FeatureMask {
    /// Node bits.
    pub nodes: BitSet,
    /// Structure bits.
    pub structures: BitSet,
}

impl FeatureMask {
    fn is_empty(&self) -> bool {
        self.nodes.0 == 0 && self.structures.0 == 0
    }
}

/// A [`Condition`] resolved against a set of names.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CompiledCondition {
    any: FeatureMask,
    all: FeatureMask,
    none: FeatureMask,
}

impl CompiledCondition {
    /// Resolves every name in `condition`; the error carries the list (`any`, `all` or `none`),
    /// the position in it and the unknown name.
    pub fn compile(condition: &Condition, names: FeatureNames<'_>) -> Result<Self, UnknownFeature> {
        let mask = |list: &'static str, items: &[String]| -> Result<FeatureMask, UnknownFeature> {
            let mut mask = FeatureMask::default();
            for (index, name) in items.iter().enumerate() {
                match names.resolve(name) {
                    Some(Feature::Node(i)) => mask.nodes.set(i, true),
                    Some(Feature::Structure(i)) => mask.structures.set(i, true),
                    None => {
                        return Err(UnknownFeature {
                            list,
                            index,
                            name: name.clone(),
                        });
                    }
                }
            }
            Ok(mask)
        };
        Ok(Self {
            any: mask("any", &condition.any)?,
            all: mask("all", &condition.all)?,
            none: mask("none", &condition.none)?,
        })
    }

    /// Whether the condition holds for these active nodes and structures.
    #[inline]
    pub fn holds(&self, nodes: BitSet, structures: BitSet) -> bool {
        let any = self.any.is_empty()
            || nodes.any_of(self.any.nodes)
            || structures.any_of(self.any.structures);
        any && nodes.all_of(self.all.nodes)
            && structures.all_of(self.all.structures)
            && !nodes.any_of(self.none.nodes)
            && !structures.any_of(self.none.structures)
    }
}

impl UnknownFeature {
    /// As an [`InvalidConfig`](crate::InvalidConfig) under the condition at `path`.
    pub fn at(self, path: &str, names: FeatureNames<'_>) -> crate::InvalidConfig {
        crate::InvalidConfig::unknown(
            format!("{path}.{}[{}]", self.list, self.index),
            "feature",
            &self.name,
            names.all(),
        )
    }
}

/// A condition named a feature that does not exist.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnknownFeature {
    /// Which list: `any`, `all` or `none`.
    pub list: &'static str,
    /// Position in that list.
    pub index: usize,
    /// The unknown name.
    pub name: String,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn condition(any: &[&str], all: &[&str], none: &[&str]) -> Condition {
        let v = |x: &[&str]| x.iter().map(|s| s.to_string()).collect();
        Condition {
            any: v(any),
            all: v(all),
            none: v(none),
        }
    }

    #[test]
    fn holds_follows_any_all_none() {
        let layout = BitLayout::from_sensor_names(&["a", "b"]);
        let structures = vec!["ahead".to_string()];
        let names = FeatureNames {
            nodes: &layout,
            structures: &structures,
        };
        let c = CompiledCondition::compile(
            &condition(&["a.near", "ahead"], &["bump"], &["stuck"]),
            names,
        )
        .unwrap();
        let bits = |xs: &[usize]| {
            let mut b = BitSet::EMPTY;
            xs.iter().for_each(|&i| b.set(i, true));
            b
        };
        assert!(c.holds(bits(&[0, 4]), BitSet::EMPTY));
        assert!(c.holds(bits(&[4]), bits(&[0])));
        assert!(!c.holds(bits(&[4]), BitSet::EMPTY), "no `any` feature");
        assert!(!c.holds(bits(&[0]), BitSet::EMPTY), "missing `all` feature");
        assert!(
            !c.holds(bits(&[0, 4, 5]), BitSet::EMPTY),
            "a `none` feature"
        );
        assert!(CompiledCondition::default().holds(BitSet::EMPTY, BitSet::EMPTY));
        let err =
            CompiledCondition::compile(&condition(&[], &["bump", "nope"], &[]), names).unwrap_err();
        assert_eq!((err.list, err.index, err.name.as_str()), ("all", 1, "nope"));
    }
}
