//! Live parameters: any instance's parameter changed while a run goes (`lida param set`),
//! validated as at load and applied at a stamp the run chooses.
//!
//! A change is generic, through the registry and the [`Module`] interface, never per kind:
//! the instance is rebuilt by its kind's constructor from the parameters it runs with, the
//! one field changed (so the constructor checks the value as at load, and a misspelt field
//! gets a did-you-mean), and the new module takes the old one's place before a cycle. A kind
//! without lasting state changes at the next cycle; a kind that keeps state across trials at
//! the next trial's start, with its state put back (where a restart rebuilds it too), so no
//! state within a trial is lost. A change that took effect is a [`ParamChange`] stamped with
//! its first cycle: what traces, reports and recordings hold, and what `lida replay --verify`
//! applies again at that stamp.

use crate::checkpoint::CheckpointError;
use crate::module::Module;
use crate::registry::{self, BuildContext, BuildError};
use lida_core::config::AgentConfig;
use lida_core::{InvalidConfig, Stamp};
use lida_graph::{Graph, Instance, Params};
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

/// A request to set `instance.field` to `value` (`lida param set` publishes it on
/// `lida/<run>/<instance>/param`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParamRequest {
    /// The instance, by its name in the graph.
    pub instance: String,
    /// The field, dotted for a nested one (`base_activation`, `learning_rate.params.beta`).
    pub field: String,
    /// The new value.
    pub value: Value,
    /// The requester's id, echoed in what answers it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub request: Option<String>,
}

/// A change that took effect: `instance.field` is `value` from the cycle (`trial`, `step`) on
/// (on `lida/<run>/<instance>/param/applied`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParamChange {
    /// The trial of the first cycle under the new value.
    pub trial: u32,
    /// Its step.
    pub step: u32,
    /// The instance.
    pub instance: String,
    /// The field.
    pub field: String,
    /// The value.
    pub value: Value,
    /// The id of the request it answers.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub request: Option<String>,
}

impl ParamChange {
    /// The change in words, for traces and logs: `attention.base_activation = 0.2`.
    pub fn describe(&self) -> String {
        format!("{}.{} = {}", self.instance, self.field, self.value)
    }
}

/// A request refused, and why (on `lida/<run>/<instance>/param/rejected`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParamRejected {
    /// The id of the request.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub request: Option<String>,
    /// The error, naming the field.
    pub error: String,
}

/// The parameters `instance` runs with, as one JSON object: its kind's section of `agent`
/// with the instance's own params over it (as [`BuildContext::params`] merges them).
pub fn effective(
    instance: &Instance,
    agent: &AgentConfig,
) -> Result<Map<String, Value>, InvalidConfig> {
    let json = |path: &str, e: serde_json::Error| InvalidConfig::new(path, e.to_string());
    let row = instance.kind().map(registry::kind);
    let mut base = match row.and_then(|r| r.section) {
        Some(section) => match serde_json::to_value(agent).map_err(|e| json(section, e))? {
            Value::Object(mut all) => match all.remove(section) {
                Some(Value::Object(fields)) => fields,
                _ => Map::new(),
            },
            _ => Map::new(),
        },
        None => Map::new(),
    };
    let own = match &instance.params {
        Params::Kind => Map::new(),
        Params::Inline(fields) => fields.clone(),
        Params::Section(name) => match agent.params.get(name) {
            Some(fields) => match serde_json::to_value(fields).map_err(|e| json(name, e))? {
                Value::Object(fields) => fields,
                _ => Map::new(),
            },
            None => Map::new(),
        },
    };
    base.extend(own);
    Ok(base)
}

/// `instance` with its `field` (dotted) set to `value`: its parameters inline and whole. A
/// field it has no parameter of is an error naming it, with the fields there are.
pub fn retuned(
    instance: &Instance,
    agent: &AgentConfig,
    field: &str,
    value: Value,
) -> Result<Instance, InvalidConfig> {
    let mut params = effective(instance, agent)?;
    let path = |upto: usize| {
        let parts: Vec<&str> = field.split('.').take(upto).collect();
        format!("{}.{}", instance.name, parts.join("."))
    };
    let parts: Vec<&str> = field.split('.').collect();
    let mut table = &mut params;
    for (depth, part) in parts.iter().enumerate() {
        let names: Vec<String> = table.keys().cloned().collect();
        let unknown = || {
            InvalidConfig::unknown(
                path(depth + 1),
                "parameter",
                part,
                names.iter().map(String::as_str),
            )
        };
        if depth + 1 == parts.len() {
            let slot = table.get_mut(*part).ok_or_else(unknown)?;
            *slot = value;
            break;
        }
        match table.get_mut(*part) {
            Some(Value::Object(inner)) => table = inner,
            Some(_) => {
                return Err(InvalidConfig::new(path(depth + 1), "not a table"));
            }
            None => return Err(unknown()),
        }
    }
    let mut retuned = instance.clone();
    retuned.params = Params::Inline(params);
    Ok(retuned)
}

/// The module of `graph`'s instance `index` with `field` set to `value`, built by its kind's
/// constructor as at load; errors name the field as `INSTANCE.FIELD`.
pub fn rebuild(
    graph: &Graph,
    index: usize,
    ctx: &BuildContext<'_>,
    field: &str,
    value: Value,
) -> Result<(Instance, Box<dyn Module>), InvalidConfig> {
    let instance = &graph.instances[index];
    let retuned = retuned(instance, ctx.agent, field, value)?;
    let mut changed = graph.clone();
    changed.instances[index] = retuned.clone();
    match registry::build(&changed, index, ctx) {
        Ok(module) => Ok((retuned, module)),
        Err(BuildError::Config { mut source, .. }) => {
            // Its params are inline now: `params.<field>` is the instance's field.
            if let Some(rest) = source.path.strip_prefix("params") {
                source.path = format!("{}{rest}", instance.name);
            }
            Err(*source)
        }
        Err(BuildError::NotAModule(name)) => Err(InvalidConfig::new(
            name,
            "not a module of the registry (the environment, an external): no live parameters",
        )),
    }
}

/// A validated change waiting for its cycle.
#[derive(Debug)]
struct Waiting {
    instance: String,
    field: String,
    value: Value,
    request: Option<String>,
    /// The module built with the new value.
    module: Box<dyn Module>,
    stateful: bool,
    /// Exactly this cycle (a change replayed); `None`: the next the kind allows.
    at: Option<(u32, u32)>,
}

/// The live parameters of (part of) a run: the graph as changed so far, the changes waiting
/// for their cycle, in the order they were asked for.
#[derive(Debug)]
pub struct Retuner {
    graph: Graph,
    waiting: Vec<Waiting>,
}

impl Retuner {
    /// The changes of a run of `graph` (none yet).
    pub fn new(graph: &Graph) -> Self {
        Self {
            graph: graph.clone(),
            waiting: Vec::new(),
        }
    }

    /// The graph with the changes asked for so far (validated ones).
    pub fn graph(&self) -> &Graph {
        &self.graph
    }

    /// The parameters instance `name` runs with, or will once its changes take effect.
    pub fn params(
        &self,
        name: &str,
        agent: &AgentConfig,
    ) -> Result<Map<String, Value>, InvalidConfig> {
        let instance = self.instance(name)?.1;
        effective(instance, agent)
    }

    fn instance(&self, name: &str) -> Result<(usize, &Instance), InvalidConfig> {
        let names = self.graph.instances.iter().map(|i| i.name.as_str());
        self.graph
            .instances
            .iter()
            .enumerate()
            .find(|(_, i)| i.name == name)
            .ok_or_else(|| InvalidConfig::unknown(name, "instance", name, names))
    }

    /// Checks `request` as at load and keeps it for the next cycle its kind allows; `at`:
    /// exactly that cycle instead (a recorded change, replayed). Refused, nothing changes.
    pub fn ask(
        &mut self,
        request: ParamRequest,
        ctx: &BuildContext<'_>,
        at: Option<(u32, u32)>,
    ) -> Result<(), InvalidConfig> {
        let (index, instance) = self.instance(&request.instance)?;
        let stateful = instance.kind().is_some_and(|k| registry::kind(k).stateful);
        let (retuned, module) = rebuild(
            &self.graph,
            index,
            ctx,
            &request.field,
            request.value.clone(),
        )?;
        self.graph.instances[index] = retuned;
        self.waiting.push(Waiting {
            instance: request.instance,
            field: request.field,
            value: request.value,
            request: request.request,
            module,
            stateful,
            at,
        });
        Ok(())
    }

    /// Whether any change waits.
    pub fn is_idle(&self) -> bool {
        self.waiting.is_empty()
    }

    /// The changes due before the cycle `stamp`, in the order asked for (taken off the
    /// waiting ones): each to [`Ready::install`] in place of its instance's module.
    pub fn due(&mut self, stamp: &Stamp) -> Vec<Ready> {
        let here = (stamp.trial, stamp.step);
        let (due, waiting): (Vec<Waiting>, Vec<Waiting>) = std::mem::take(&mut self.waiting)
            .into_iter()
            .partition(|w| match w.at {
                Some(at) => at == here,
                None => !w.stateful || stamp.step == 0,
            });
        self.waiting = waiting;
        due.into_iter()
            .map(|w| Ready {
                change: ParamChange {
                    trial: stamp.trial,
                    step: stamp.step,
                    instance: w.instance,
                    field: w.field,
                    value: w.value,
                    request: w.request,
                },
                module: w.module,
                stateful: w.stateful,
            })
            .collect()
    }
}

/// A change due now: its module, built with the new value, and the change it makes.
#[derive(Debug)]
pub struct Ready {
    /// The change, stamped with the cycle it takes effect at.
    pub change: ParamChange,
    module: Box<dyn Module>,
    stateful: bool,
}

impl Ready {
    /// Puts the new module in place of `old` (a stateful one with `old`'s state), told the
    /// trial; returns the change made.
    pub fn install(mut self, old: &mut Box<dyn Module>) -> Result<ParamChange, CheckpointError> {
        let json = |source| CheckpointError::Json {
            component: self.change.instance.clone(),
            source,
        };
        if self.stateful
            && let Some(snapshot) = old.snapshot().map_err(json)?
        {
            let state = snapshot.state().map_err(json)?;
            self.module.restore(&state)?;
        }
        self.module.start_trial(self.change.trial);
        *old = self.module;
        Ok(self.change)
    }
}

#[cfg(test)]
mod tests;
