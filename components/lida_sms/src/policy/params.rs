//! A built-in policy's description (name, formula, source, parameters with defaults and ranges)
//! and the reading of its parameters from the config, checked against that description: the
//! one table that both `lida policies` and the validation of agent files derive from.

use lida_core::InvalidConfig;
use lida_core::config::{LearningRateConfig, Scope};
use std::fmt;

/// What a built-in policy is: the text `lida policies` prints and the parameters it accepts.
#[derive(Debug)]
pub struct PolicyInfo {
    /// The name in TOML (`learning_rate.policy`).
    pub name: &'static str,
    /// The rule, in one or two lines.
    pub rule: &'static str,
    /// Where the rule comes from.
    pub source: &'static str,
    /// Whether it keeps a memory whose scope (`fsm` or `entry`) the config may choose.
    pub scoped: bool,
    /// Its parameters.
    pub params: &'static [ParamSpec],
}

/// One numeric parameter of a policy.
#[derive(Debug)]
pub struct ParamSpec {
    /// The key under `params`.
    pub name: &'static str,
    /// Its default (none: required).
    pub default: Option<f64>,
    /// The values it accepts.
    pub range: Range,
    /// What it is.
    pub doc: &'static str,
}

/// The values a parameter accepts (all finite).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Range {
    /// Any finite number.
    Any,
    /// lo ≤ x ≤ hi.
    Closed(f64, f64),
    /// lo < x ≤ hi.
    LeftOpen(f64, f64),
    /// x ≥ lo.
    AtLeast(f64),
    /// x > lo.
    Above(f64),
    /// An integer with lo ≤ x ≤ hi.
    Integer(u32, u32),
}

impl Range {
    /// Whether `x` (finite) is accepted.
    pub fn contains(self, x: f64) -> bool {
        match self {
            Range::Any => true,
            Range::Closed(lo, hi) => lo <= x && x <= hi,
            Range::LeftOpen(lo, hi) => lo < x && x <= hi,
            Range::AtLeast(lo) => x >= lo,
            Range::Above(lo) => x > lo,
            Range::Integer(lo, hi) => x.fract() == 0.0 && f64::from(lo) <= x && x <= f64::from(hi),
        }
    }
}

impl fmt::Display for Range {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Range::Any => write!(f, "any finite number"),
            Range::Closed(lo, hi) => write!(f, "[{lo}, {hi}]"),
            Range::LeftOpen(lo, hi) => write!(f, "({lo}, {hi}]"),
            Range::AtLeast(lo) => write!(f, "≥ {lo}"),
            Range::Above(lo) => write!(f, "> {lo}"),
            Range::Integer(lo, hi) => write!(f, "an integer in [{lo}, {hi}]"),
        }
    }
}

/// A policy's parameters as read from its config, checked against its [`PolicyInfo`].
#[derive(Debug)]
pub struct Params<'a> {
    info: &'static PolicyInfo,
    config: &'a LearningRateConfig,
}

impl<'a> Params<'a> {
    /// Checks `config` against `info`: no unknown parameter, each value finite and in range,
    /// every required one present, a scope only if the policy has one. Errors carry paths
    /// relative to the `learning_rate` table.
    pub fn read(
        info: &'static PolicyInfo,
        config: &'a LearningRateConfig,
    ) -> Result<Self, InvalidConfig> {
        if config.scope.is_some() && !info.scoped {
            return Err(InvalidConfig::new(
                "scope",
                format!(
                    "policy `{}` keeps no memory with a scope (only `dynamic` and `herzfeld` do)",
                    info.name
                ),
            ));
        }
        no_script_fields(info.name, config)?;
        let known = || info.params.iter().map(|p| p.name);
        for (name, &value) in &config.params {
            let path = format!("params.{name}");
            let Some(spec) = info.params.iter().find(|p| p.name == name) else {
                let mut e = InvalidConfig::unknown(path, "parameter", name, known());
                let names: Vec<&str> = known().collect();
                e.message += &format!(" (`{}` takes: {})", info.name, names.join(", "));
                return Err(e);
            };
            if !value.is_finite() || !spec.range.contains(value) {
                let message = format!("must be {}, got {value}", spec.range);
                return Err(InvalidConfig::new(path, message));
            }
        }
        if let Some(missing) = info
            .params
            .iter()
            .find(|p| p.default.is_none() && !config.params.contains_key(p.name))
        {
            return Err(InvalidConfig::new(
                format!("params.{}", missing.name),
                format!("missing parameter ({})", missing.doc),
            ));
        }
        Ok(Self { info, config })
    }

    /// The value of `name`, or its default. A name that is not one of the policy's parameters
    /// is an error in every build (a misspelt name in a policy's `build` would otherwise read
    /// NaN); a required one is present after [`Params::read`].
    pub fn get(&self, name: &str) -> Result<f64, InvalidConfig> {
        let Some(spec) = self.info.params.iter().find(|p| p.name == name) else {
            let known = self.info.params.iter().map(|p| p.name);
            let mut e = InvalidConfig::unknown(format!("params.{name}"), "parameter", name, known);
            e.message += &format!(" (policy `{}` has no such parameter)", self.info.name);
            return Err(e);
        };
        self.config
            .params
            .get(name)
            .copied()
            .or(spec.default)
            .ok_or_else(|| {
                InvalidConfig::new(
                    format!("params.{name}"),
                    format!("missing parameter ({})", spec.doc),
                )
            })
    }

    /// The scope (default `fsm`).
    pub fn scope(&self) -> Scope {
        self.config.scope.unwrap_or_default()
    }
}

/// Rejects the fields only `policy = "script"` takes (`script`, `max_operations`) in the
/// config of `policy`.
pub(crate) fn no_script_fields(
    policy: &str,
    config: &LearningRateConfig,
) -> Result<(), InvalidConfig> {
    for (field, given) in [
        ("script", config.script.is_some()),
        ("max_operations", config.max_operations.is_some()),
    ] {
        if given {
            return Err(InvalidConfig::new(
                field,
                format!("only policy = \"script\" takes `{field}`, not `{policy}`"),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_accept_what_they_say() {
        assert!(Range::LeftOpen(0.0, 1.0).contains(1.0));
        assert!(!Range::LeftOpen(0.0, 1.0).contains(0.0));
        assert!(Range::Closed(0.0, 1.0).contains(0.0));
        assert!(!Range::AtLeast(0.0).contains(-1e-9));
        assert!(!Range::Above(0.0).contains(0.0));
        assert!(Range::Integer(1, 4).contains(4.0));
        assert!(!Range::Integer(1, 4).contains(2.5));
        assert_eq!(Range::LeftOpen(0.0, 1.0).to_string(), "(0, 1]");
    }

    /// `Params::get` of a name the policy does not have read NaN in release builds.
    #[test]
    fn a_misspelt_parameter_name_is_an_error_in_every_build() {
        let mut config = LearningRateConfig::named("dynamic");
        config.params.insert("theta".into(), 0.5);
        let params = Params::read(&super::super::dynamic::INFO, &config).expect("valid");
        assert_eq!(params.get("theta"), Ok(0.5));
        let e = params.get("thetta").expect_err("a misspelt name");
        assert_eq!(e.path, "params.thetta");
        assert!(
            e.message.contains("unknown parameter `thetta`"),
            "{}",
            e.message
        );
        assert!(
            e.candidates.iter().any(|c| c == "theta"),
            "{:?}",
            e.candidates
        );
    }
}
