//! Learning-rate policies: how β of eq. (1) is set. An open set: a trait, and a registry keyed
//! by the policy's TOML name, so a new policy plugs in without touching the SMS.
//!
//! Built in: `constant` (param `beta`) and `dynamic`, the paper's β = 1/(1 + e^(−θt)) with
//! t = n − 2s (param `theta`, default 1.0).

use crate::ErrorMemory;
use lida_core::InvalidConfig;
use std::collections::BTreeMap;
use std::fmt::Debug;

/// A learning-rate policy. β is computed from the error memory *before* the current error is
/// added to it.
pub trait LearningRatePolicy: Debug + Send {
    /// The learning rate for the next update.
    fn beta(&self, memory: &ErrorMemory) -> f64;
}

/// Builds a policy from its parameters; errors name the parameter (path relative to `params`).
pub type PolicyFactory =
    fn(&BTreeMap<String, f64>) -> Result<Box<dyn LearningRatePolicy>, InvalidConfig>;

/// The policies an agent config may name.
#[derive(Clone, Debug)]
pub struct PolicyRegistry {
    factories: BTreeMap<String, PolicyFactory>,
}

impl Default for PolicyRegistry {
    fn default() -> Self {
        Self::with_builtins()
    }
}

impl PolicyRegistry {
    /// An empty registry.
    pub fn empty() -> Self {
        Self {
            factories: BTreeMap::new(),
        }
    }

    /// The registry with `constant` and `dynamic`.
    pub fn with_builtins() -> Self {
        let mut registry = Self::empty();
        registry.register("constant", Constant::build);
        registry.register("dynamic", Dynamic::build);
        registry
    }

    /// Adds (or replaces) the policy called `name`.
    pub fn register(&mut self, name: &str, factory: PolicyFactory) {
        self.factories.insert(name.to_owned(), factory);
    }

    /// Registered names, sorted.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.factories.keys().map(String::as_str)
    }

    /// Builds the policy `name` with `params`. Errors carry paths relative to the
    /// `learning_rate` table (`policy`, `params.beta`, ...).
    pub fn build(
        &self,
        name: &str,
        params: &BTreeMap<String, f64>,
    ) -> Result<Box<dyn LearningRatePolicy>, InvalidConfig> {
        let factory = self.factories.get(name).ok_or_else(|| {
            InvalidConfig::unknown("policy", "learning-rate policy", name, self.names())
        })?;
        factory(params)
    }
}

/// Reads the parameters of a policy: takes the known ones, rejects any other.
struct Params<'a> {
    params: &'a BTreeMap<String, f64>,
    known: &'static [&'static str],
}

impl<'a> Params<'a> {
    fn new(
        params: &'a BTreeMap<String, f64>,
        known: &'static [&'static str],
    ) -> Result<Self, InvalidConfig> {
        if let Some(unknown) = params.keys().find(|k| !known.contains(&k.as_str())) {
            return Err(InvalidConfig::unknown(
                format!("params.{unknown}"),
                "parameter",
                unknown,
                known.iter().copied(),
            ));
        }
        Ok(Self { params, known })
    }

    fn get(&self, name: &str, default: Option<f64>) -> Result<f64, InvalidConfig> {
        debug_assert!(self.known.contains(&name));
        match (self.params.get(name), default) {
            (Some(v), _) if v.is_finite() => Ok(*v),
            (Some(v), _) => Err(InvalidConfig::new(
                format!("params.{name}"),
                format!("must be finite, got {v}"),
            )),
            (None, Some(d)) => Ok(d),
            (None, None) => Err(InvalidConfig::new(
                format!("params.{name}"),
                "missing parameter",
            )),
        }
    }
}

/// β fixed for the whole run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Constant {
    /// The learning rate.
    pub beta: f64,
}

impl Constant {
    fn build(params: &BTreeMap<String, f64>) -> Result<Box<dyn LearningRatePolicy>, InvalidConfig> {
        let beta = Params::new(params, &["beta"])?.get("beta", None)?;
        if !(0.0..=1.0).contains(&beta) {
            return Err(InvalidConfig::new(
                "params.beta",
                format!("must lie in [0, 1], got {beta}"),
            ));
        }
        Ok(Box::new(Self { beta }))
    }
}

impl LearningRatePolicy for Constant {
    fn beta(&self, _memory: &ErrorMemory) -> f64 {
        self.beta
    }
}

/// The paper's dynamic learning rate, eq. (2) and (3): β = 1/(1 + e^(−θ(n − 2s))).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dynamic {
    /// θ: how strongly the stability t moves β.
    pub theta: f64,
}

impl Dynamic {
    fn build(params: &BTreeMap<String, f64>) -> Result<Box<dyn LearningRatePolicy>, InvalidConfig> {
        let theta = Params::new(params, &["theta"])?.get("theta", Some(1.0))?;
        Ok(Box::new(Self { theta }))
    }
}

impl LearningRatePolicy for Dynamic {
    fn beta(&self, memory: &ErrorMemory) -> f64 {
        1.0 / (1.0 + (-memory.t() * self.theta).exp())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params(kv: &[(&str, f64)]) -> BTreeMap<String, f64> {
        kv.iter().map(|(k, v)| (k.to_string(), *v)).collect()
    }

    #[test]
    fn dynamic_beta_matches_hand_computed_values() {
        let registry = PolicyRegistry::with_builtins();
        let p = registry.build("dynamic", &params(&[])).unwrap();
        let memory = |n, s| ErrorMemory {
            n,
            s,
            last_positive: None,
        };
        assert_eq!(p.beta(&memory(0, 0)), 0.5);
        // t = 3 - 2 = 1: 1 / (1 + e^-1) = 0.7310585786300049
        assert!((p.beta(&memory(3, 1)) - 0.731_058_578_630_004_9).abs() < 1e-15);
        // t = 4 - 8 = -4: 1 / (1 + e^4) = 0.01798620996209156
        assert!((p.beta(&memory(4, 4)) - 0.017_986_209_962_091_56).abs() < 1e-15);
        let p = registry
            .build("dynamic", &params(&[("theta", 0.5)]))
            .unwrap();
        // t = 2, θt = 1
        assert!((p.beta(&memory(2, 0)) - 0.731_058_578_630_004_9).abs() < 1e-15);
    }

    #[test]
    fn constant_beta_ignores_memory() {
        let p = PolicyRegistry::with_builtins()
            .build("constant", &params(&[("beta", 0.1)]))
            .unwrap();
        assert_eq!(
            p.beta(&ErrorMemory {
                n: 9,
                s: 1,
                last_positive: Some(true)
            }),
            0.1
        );
    }

    #[test]
    fn bad_names_and_params_are_errors_naming_them() {
        let r = PolicyRegistry::with_builtins();
        let e = r.build("dynamc", &params(&[])).unwrap_err();
        assert_eq!(e.path, "policy");
        assert!(e.candidates.contains(&"dynamic".to_string()));
        assert_eq!(
            r.build("constant", &params(&[])).unwrap_err().path,
            "params.beta"
        );
        assert_eq!(
            r.build("constant", &params(&[("beta", 1.5)]))
                .unwrap_err()
                .path,
            "params.beta"
        );
        assert_eq!(
            r.build("dynamic", &params(&[("tetha", 1.0)]))
                .unwrap_err()
                .path,
            "params.tetha"
        );
    }

    #[test]
    fn registry_is_open() {
        #[derive(Debug)]
        struct Half;
        impl LearningRatePolicy for Half {
            fn beta(&self, m: &ErrorMemory) -> f64 {
                0.5 / (1.0 + m.n as f64)
            }
        }
        let mut r = PolicyRegistry::with_builtins();
        r.register("half", |_| Ok(Box::new(Half)));
        let p = r.build("half", &BTreeMap::new()).unwrap();
        assert_eq!(
            p.beta(&ErrorMemory {
                n: 1,
                s: 0,
                last_positive: None
            }),
            0.25
        );
    }
}
