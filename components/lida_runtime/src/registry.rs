//! The registry of module kinds: one row per kind with its name and ports (the port table's
//! rows of it, `lida_graph::ports`), its constructor, the agent file's section it is built
//! from, its docs and whether it keeps state across trials. Executors build modules from
//! here and nowhere else; no code outside this file and the modules' own matches on a kind.

use crate::module::Module;
use lida_config::layout_of;
use lida_core::config::{AgentConfig, WorldConfig};
use lida_core::{BitLayout, InvalidConfig};
use lida_graph::{ComponentKind, Graph, Instance, Params, PortSpec};
use lida_sms::PolicyRegistry;
use serde::Serialize;
use serde::de::DeserializeOwned;

/// What every constructor is given: the run's configs and what several modules share.
#[derive(Debug)]
pub struct BuildContext<'a> {
    /// The agent.
    pub agent: &'a AgentConfig,
    /// The world.
    pub world: &'a WorldConfig,
    /// The run's seed (random streams are derived from it per component and trial).
    pub seed: u64,
    /// The learning-rate policies a module may resolve.
    pub policies: &'a PolicyRegistry,
    /// The names of the world's sensory bits.
    pub layout: BitLayout,
    /// The CSM's structures, by index.
    pub structures: Vec<String>,
    /// The world's commands, by index.
    pub commands: Vec<String>,
}

impl<'a> BuildContext<'a> {
    /// The context of a run of `agent` in `world` with `seed`.
    pub fn new(
        agent: &'a AgentConfig,
        world: &'a WorldConfig,
        seed: u64,
        policies: &'a PolicyRegistry,
    ) -> Result<Self, InvalidConfig> {
        let layout = layout_of(world);
        let csm = lida_perception::CurrentSituationalModel::new(&agent.perception, &layout)?;
        let structures = csm.structure_names();
        let pm = lida_action::ProceduralMemory::new(&agent.procedural_memory, &layout, structures)?;
        lida_config::check_behaviour(agent, &pm)?;
        Ok(Self {
            agent,
            world,
            seed,
            policies,
            structures: structures.to_vec(),
            commands: world
                .robot
                .commands
                .iter()
                .map(|c| c.name.clone())
                .collect(),
            layout,
        })
    }
}

impl BuildContext<'_> {
    /// The parameters of `instance`: the agent's `section` of its kind (`agent`), with the
    /// fields its `params` give (inline in the graph, or a named `[params.<name>]` section of
    /// the agent file) over them. Errors name the field where it was written: `params.<field>`
    /// (inline), `params.<name>.<field>`, or `<section>.<field>`.
    pub fn params<T: Serialize + DeserializeOwned + Clone>(
        &self,
        instance: &Instance,
        section: &str,
        agent: &T,
    ) -> Result<T, InvalidConfig> {
        let (fields, prefix) = match &instance.params {
            Params::Kind => return Ok(agent.clone()),
            Params::Inline(fields) => (fields.clone(), "params".to_owned()),
            Params::Section(name) => {
                let Some(fields) = self.agent.params.get(name) else {
                    return Err(InvalidConfig::unknown(
                        "params",
                        "parameter section of the agent file",
                        name,
                        self.agent.params.keys().map(String::as_str),
                    ));
                };
                let fields = serde_json::to_value(fields)
                    .map_err(|e| InvalidConfig::new(format!("params.{name}"), e.to_string()))?;
                let serde_json::Value::Object(fields) = fields else {
                    return Err(InvalidConfig::new(format!("params.{name}"), "not a table"));
                };
                (fields, format!("params.{name}"))
            }
        };
        let mut value =
            serde_json::to_value(agent).map_err(|e| InvalidConfig::new(section, e.to_string()))?;
        if let serde_json::Value::Object(base) = &mut value {
            base.extend(fields);
        }
        serde_path_to_error::deserialize(value).map_err(|e| {
            let mut path = e.path().to_string();
            let message = e.into_inner().to_string();
            // "unknown field `x`, expected ...": the path names the table; the key is `x`.
            if let Some(field) = message
                .strip_prefix("unknown field `")
                .and_then(|rest| rest.split('`').next())
            {
                path = match path.as_str() {
                    "." | "" => field.to_owned(),
                    table if table == field || table.ends_with(&format!(".{field}")) => {
                        table.to_owned()
                    }
                    table => format!("{table}.{field}"),
                };
            }
            match path.as_str() {
                "." | "" => InvalidConfig::new(prefix, message),
                _ => InvalidConfig::new(format!("{prefix}.{path}"), message),
            }
        })
    }
}

/// A module's complaint about a field of `section`, moved to where `instance`'s parameters
/// were written (see [`BuildContext::params`]).
pub fn relocate(mut e: InvalidConfig, section: &str, instance: &Instance) -> InvalidConfig {
    let prefix = match &instance.params {
        Params::Kind => return e,
        Params::Inline(_) => "params".to_owned(),
        Params::Section(name) => format!("params.{name}"),
    };
    if let Some(rest) = e.path.strip_prefix(section) {
        e.path = format!("{prefix}{rest}");
    }
    e
}

/// A constructor: the module of its kind for `instance`, from the configs.
pub type Build = fn(&BuildContext<'_>, &Instance) -> Result<Box<dyn Module>, InvalidConfig>;

/// One row of the registry.
#[derive(Clone, Copy, Debug)]
pub struct Kind {
    /// The kind (its name and ports are the port table's).
    pub kind: ComponentKind,
    /// Its constructor (`None`: the environment, which the executor drives itself).
    pub build: Option<Build>,
    /// The agent file's section it is built from (`None`: none).
    pub section: Option<&'static str>,
    /// What it is, for `lida graph` and the docs.
    pub doc: &'static str,
    /// Whether it keeps state across trials (its checkpoint is taken at each trial's start).
    pub stateful: bool,
    /// Whether it takes live learning-rate switches (`lida policy set`) and remote policies.
    pub learns: bool,
}

impl Kind {
    /// Its name in graph files.
    pub fn name(&self) -> &'static str {
        self.kind.name()
    }

    /// Its input ports, in the order its module reads them.
    pub fn inputs(&self) -> impl Iterator<Item = &'static PortSpec> {
        self.kind.inputs()
    }

    /// Its output ports, in the order its module writes them.
    pub fn outputs(&self) -> impl Iterator<Item = &'static PortSpec> {
        self.kind.outputs()
    }
}

use crate::modules as m;

/// Every kind, in data-flow order.
pub const KINDS: &[Kind] = &[
    Kind {
        kind: ComponentKind::Environment,
        build: None,
        section: None,
        doc: "The rapier world: owns time, senses, applies the motor command.",
        stateful: false,
        learns: false,
    },
    Kind {
        kind: ComponentKind::SensoryMemory,
        build: Some(m::sensory_memory::build),
        section: None,
        doc: "Sensory Memory: the sensors' bits of the current frame.",
        stateful: false,
        learns: false,
    },
    Kind {
        kind: ComponentKind::Pam,
        build: Some(m::pam::build),
        section: Some("perception"),
        doc: "Feature detectors and Perceptual Associative Memory: one node per bit.",
        stateful: false,
        learns: false,
    },
    Kind {
        kind: ComponentKind::Csm,
        build: Some(m::csm::build),
        section: Some("perception"),
        doc: "The Current Situational Model and its structure-building codelets.",
        stateful: false,
        learns: false,
    },
    Kind {
        kind: ComponentKind::Attention,
        build: Some(m::attention::build),
        section: Some("attention"),
        doc: "An attention codelet: brings (part of) the situation to the Global Workspace.",
        stateful: false,
        learns: false,
    },
    Kind {
        kind: ComponentKind::GlobalWorkspace,
        build: Some(m::global_workspace::build),
        section: Some("global_workspace"),
        doc: "The Global Workspace: coalitions compete, the winner is broadcast.",
        stateful: true,
        learns: false,
    },
    Kind {
        kind: ComponentKind::ProceduralMemory,
        build: Some(m::procedural_memory::build),
        section: Some("procedural_memory"),
        doc: "Procedural Memory: schemes instantiate behaviours from the broadcast.",
        stateful: false,
        learns: false,
    },
    Kind {
        kind: ComponentKind::ActionSelection,
        build: Some(m::action_selection::build),
        section: Some("action_selection"),
        doc: "Action Selection: the most active behaviour above threshold.",
        stateful: false,
        learns: false,
    },
    Kind {
        kind: ComponentKind::Sms,
        build: Some(m::sms::build),
        section: Some("sms"),
        doc: "The Sensory Motor System: motor plans, rewards and learning (eq. 1).",
        stateful: true,
        learns: true,
    },
    Kind {
        kind: ComponentKind::Expectation,
        build: Some(m::expectation::build),
        section: None,
        doc: "An expectation codelet: brings an action's missing result to consciousness.",
        stateful: false,
        learns: false,
    },
];

/// The row of `kind`.
pub fn kind(kind: ComponentKind) -> &'static Kind {
    KINDS.iter().find(|k| k.kind == kind).unwrap_or(&KINDS[0])
}

/// Why an instance could not be built.
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    /// Its config does not fit (normally caught by validation first).
    #[error("`{instance}`: {source}")]
    Config {
        /// The instance.
        instance: String,
        /// Its index in the graph.
        index: usize,
        /// Whether the field is the graph file's (inline `params`; else the agent file's).
        in_graph: bool,
        /// The module's complaint.
        source: InvalidConfig,
    },
    /// It is not a module of the registry (the environment, or an external component).
    #[error("`{0}` is not a module the registry builds")]
    NotAModule(String),
}

/// The module of the graph's instance `index`, built by its kind's constructor.
pub fn build(
    graph: &Graph,
    index: usize,
    ctx: &BuildContext<'_>,
) -> Result<Box<dyn Module>, BuildError> {
    let instance = &graph.instances[index];
    let not_a_module = || BuildError::NotAModule(instance.name.clone());
    let row = instance.kind().map(kind).ok_or_else(not_a_module)?;
    let build = row.build.ok_or_else(not_a_module)?;
    build(ctx, instance).map_err(|source| {
        let source = match row.section {
            Some(section) => relocate(source, section, instance),
            None => source,
        };
        BuildError::Config {
            instance: instance.name.clone(),
            index,
            // Inline params (or none, for a kind without a section) are the graph's.
            in_graph: !matches!(instance.params, Params::Section(_))
                && source.path.starts_with("params"),
            source,
        }
    })
}

/// Builds every module of `graph` once, as a run would: the validation of the graph's
/// parameters against the configs (a module's constructor is the one place a field's meaning
/// is checked).
pub fn validate(graph: &Graph, ctx: &BuildContext<'_>) -> Result<(), BuildError> {
    for (index, instance) in graph.instances.iter().enumerate() {
        if instance.kind().is_some_and(|k| kind(k).build.is_some()) {
            build(graph, index, ctx)?;
        }
    }
    Ok(())
}

/// Builds every module of `graph` once from the configs, as a run will: an instance's params
/// that do not fit its kind are an error naming the file (the graph's for inline params, the
/// agent's otherwise), the line and the field.
#[allow(clippy::result_large_err)] // a config error, once, at start-up
pub fn check_params(
    agent: &lida_config::Loaded<AgentConfig>,
    world: &WorldConfig,
    graph: &lida_config::Loaded<Graph>,
) -> Result<(), lida_config::ConfigError> {
    let policies = PolicyRegistry::with_builtins();
    let ctx =
        BuildContext::new(&agent.config, world, 0, &policies).map_err(|e| agent.locate(&e))?;
    match validate(&graph.config, &ctx) {
        Err(BuildError::Config {
            index,
            in_graph,
            mut source,
            ..
        }) => Err(if in_graph {
            source.path = format!("component[{index}].{}", source.path);
            graph.locate(&source)
        } else {
            agent.locate(&source)
        }),
        Err(BuildError::NotAModule(_)) | Ok(()) => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_kind_of_the_port_table_has_one_row() {
        for k in ComponentKind::ALL {
            let rows: Vec<_> = KINDS.iter().filter(|r| r.kind == k).collect();
            assert_eq!(rows.len(), 1, "{k:?}");
            assert!(!rows[0].doc.is_empty());
            assert_eq!(rows[0].build.is_none(), k.owns_time(), "{k:?}");
        }
        assert_eq!(KINDS.len(), ComponentKind::ALL.len());
    }
}
