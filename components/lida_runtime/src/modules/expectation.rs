//! An expectation codelet (LIDA: an attention codelet that watches for the result an action
//! was expected to bring, and brings the news to consciousness when it did not come). It
//! remembers the situation of the previous cycle; when that situation held every structure
//! of `after` (an action under way, e.g. `pushing`) and this cycle's lacks one of `expect`,
//! the expectation failed: it brings a coalition of the situation (whole, or only what it
//! attends to: the nodes and the expected structures that are there) with
//! `base_activation`. Otherwise it has nothing to say (a `null` coalition).
//!
//! Params come from the graph only (`params = { after = [..], expect = [..] }`): the agent
//! file has no section of this kind. It keeps no state across trials (the previous
//! situation is forgotten at each trial's start).

use crate::expect_body;
use crate::module::{Body, Inputs, Module, ModuleError};
use crate::registry::BuildContext;
use lida_core::config::AttentionContent;
use lida_core::{BitSet, Coalition, InvalidConfig, Situation, Stamp};
use lida_graph::Instance;
use serde::{Deserialize, Serialize};

/// An expectation codelet's params.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExpectationConfig {
    /// The structures whose presence in the previous cycle raises the expectation.
    #[serde(default)]
    pub after: Vec<String>,
    /// The structures expected in this cycle's situation.
    #[serde(default)]
    pub expect: Vec<String>,
    /// Activation of the coalition of a failed expectation.
    #[serde(default = "one")]
    pub base_activation: f64,
    /// What it brings: the whole situation, or the nodes and the expected structures present.
    #[serde(default)]
    pub content: AttentionContent,
}

fn one() -> f64 {
    1.0
}

/// The expectation codelet.
#[derive(Clone, Debug)]
pub struct ExpectationCodelet {
    name: String,
    after: BitSet,
    expect: BitSet,
    activation: f64,
    content: AttentionContent,
    previous: Option<BitSet>,
}

/// The structures `names` (field `field` of the params) as a mask over `structures`.
fn mask(field: &str, names: &[String], structures: &[String]) -> Result<BitSet, InvalidConfig> {
    let mut mask = BitSet::EMPTY;
    for (j, name) in names.iter().enumerate() {
        let Some(index) = structures.iter().position(|s| s == name) else {
            let known = structures.iter().map(String::as_str);
            let path = format!("params.{field}[{j}]");
            return Err(InvalidConfig::unknown(path, "structure", name, known));
        };
        mask.set(index, true);
    }
    Ok(mask)
}

impl ExpectationCodelet {
    /// The codelet `name` over the CSM's `structures`.
    pub fn new(
        name: &str,
        config: &ExpectationConfig,
        structures: &[String],
    ) -> Result<Self, InvalidConfig> {
        if config.after.is_empty() || config.expect.is_empty() {
            return Err(InvalidConfig::new(
                "params",
                "an expectation codelet needs `after` and `expect`: the structures of an action under way and those it should bring",
            ));
        }
        let activation = config.base_activation;
        if !activation.is_finite() || activation < 0.0 {
            let message = format!("must be finite and ≥ 0, got {activation}");
            return Err(InvalidConfig::new("params.base_activation", message));
        }
        Ok(Self {
            name: name.to_owned(),
            after: mask("after", &config.after, structures)?,
            expect: mask("expect", &config.expect, structures)?,
            activation,
            content: config.content,
            previous: None,
        })
    }

    /// The coalition of this cycle's `situation`, if the expectation failed.
    fn observe(&mut self, situation: &Situation) -> Option<Coalition> {
        let now = situation.structures;
        let raised = self
            .previous
            .replace(now)
            .is_some_and(|before| before.0 & self.after.0 == self.after.0);
        if !raised || now.0 & self.expect.0 == self.expect.0 {
            return None;
        }
        let content = match self.content {
            AttentionContent::Whole => situation.clone(),
            AttentionContent::Attended => Situation {
                nodes: situation.nodes,
                structures: BitSet(now.0 & self.expect.0),
            },
        };
        Some(Coalition {
            codelet: self.name.clone(),
            content,
            activation: self.activation,
        })
    }
}

/// Builds the codelet `instance` from its params.
pub(crate) fn build(
    ctx: &BuildContext<'_>,
    instance: &Instance,
) -> Result<Box<dyn Module>, InvalidConfig> {
    let config = ctx.params(instance, "params", &ExpectationConfig::default())?;
    let codelet = ExpectationCodelet::new(&instance.name, &config, &ctx.structures)?;
    Ok(Box::new(codelet))
}

impl Module for ExpectationCodelet {
    fn start_trial(&mut self, _trial: u32) {
        self.previous = None;
    }

    fn process(
        &mut self,
        _: &Stamp,
        inputs: &Inputs<'_>,
        out: &mut Vec<Body>,
    ) -> Result<(), ModuleError> {
        let situation = expect_body!(inputs, 0, Situation);
        out.push(Body::Coalition(self.observe(situation)));
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn situation(structures: u64) -> Situation {
        Situation {
            nodes: BitSet(0b1),
            structures: BitSet(structures),
        }
    }

    #[test]
    fn it_speaks_when_an_expected_result_does_not_come() {
        let structures = ["ahead".to_owned(), "pushing".to_owned()];
        let config = ExpectationConfig {
            after: vec!["pushing".into()],
            expect: vec!["pushing".into()],
            base_activation: 3.0,
            content: AttentionContent::Whole,
        };
        let mut codelet = ExpectationCodelet::new("e", &config, &structures).unwrap();
        // Nothing expected yet, then pushing goes on (met), then it stops (failed).
        assert_eq!(codelet.observe(&situation(0b01)), None);
        assert_eq!(
            codelet.observe(&situation(0b10)),
            None,
            "nothing raised yet"
        );
        assert_eq!(codelet.observe(&situation(0b10)), None, "met");
        let failed = codelet.observe(&situation(0b01)).expect("failed");
        assert_eq!((failed.codelet.as_str(), failed.activation), ("e", 3.0));
        assert_eq!(failed.content, situation(0b01));
        assert_eq!(codelet.observe(&situation(0b01)), None, "no longer raised");
        Module::start_trial(&mut codelet, 1);
        assert_eq!(
            codelet.observe(&situation(0b01)),
            None,
            "a new trial forgets"
        );
    }

    #[test]
    fn its_params_are_checked_naming_the_field() {
        let structures = ["pushing".to_owned()];
        let mut config = ExpectationConfig::default();
        let e = ExpectationCodelet::new("e", &config, &structures).unwrap_err();
        assert_eq!(e.path, "params");
        config.after = vec!["pushing".into()];
        config.expect = vec!["pusing".into()];
        let e = ExpectationCodelet::new("e", &config, &structures).unwrap_err();
        assert_eq!(e.path, "params.expect[0]");
        assert_eq!(e.candidates, ["pushing"]);
    }
}
