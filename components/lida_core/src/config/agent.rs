//! The agent: perception, attention, Global Workspace, Procedural Memory, Action Selection and
//! the Sensory Motor System with its FSM network, reward schedules and learning-rate policy.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

use super::is_zero;

/// A whole agent file, after merging it over its `extends` base.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AgentConfig {
    /// Condition name (e.g. `dynamic`); used in tables, plots and file names.
    pub name: String,
    /// One line saying what this condition is.
    #[serde(default)]
    pub description: String,
    /// Feature detectors, PAM and the Current Situational Model.
    pub perception: PerceptionConfig,
    /// The attention codelet.
    pub attention: AttentionConfig,
    /// The Global Workspace competition.
    pub global_workspace: GlobalWorkspaceConfig,
    /// Procedural Memory.
    pub procedural_memory: ProceduralMemoryConfig,
    /// Action Selection.
    pub action_selection: ActionSelectionConfig,
    /// The Sensory Motor System.
    pub sms: SmsConfig,
    /// Named parameter sections for the graph's instances (`[params.<name>]`).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub params: ParamSections,
}

/// Feature detectors and PAM (one node per sensory bit) and the structure-building codelets of
/// the Current Situational Model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PerceptionConfig {
    /// Activation a feature detector gives a PAM node whose bit is on.
    pub node_activation: f64,
    /// A PAM node takes part in the percept when its activation reaches this threshold.
    pub perception_threshold: f64,
    /// Structure-building codelets (`[[perception.structure]]`), each building one structure.
    #[serde(default, rename = "structure")]
    pub structures: Vec<StructureConfig>,
}

/// A structure-building codelet: builds the structure `name` over the nodes when `when` holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StructureConfig {
    /// Name of the structure (usable in conditions beside node names).
    pub name: String,
    /// When the codelet builds it (over node names).
    pub when: Condition,
}

/// A condition over named features: node (bit) names and, where allowed, structure names.
/// Empty lists hold trivially.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Condition {
    /// At least one of these is active (ignored when empty).
    #[serde(default)]
    pub any: Vec<String>,
    /// All of these are active.
    #[serde(default)]
    pub all: Vec<String>,
    /// None of these is active.
    #[serde(default)]
    pub none: Vec<String>,
}

/// The attention codelet concerned with the whole current situation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AttentionConfig {
    /// Activation of the coalition it forms.
    pub base_activation: f64,
    /// Added to the activation per active structure of its content (salience of an organised
    /// situation).
    pub structure_bonus: f64,
    /// The structures that must all be present for it to speak (none: it always speaks, as
    /// the paper's codelet); otherwise it publishes a `null` coalition.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub requires: Vec<String>,
    /// What it brings to the Global Workspace: the whole situation (the paper's codelet), or
    /// only what it attends to (the situation's nodes and the required structures).
    #[serde(default, skip_serializing_if = "AttentionContent::is_whole")]
    pub content: AttentionContent,
}

/// What an attention codelet brings to consciousness.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AttentionContent {
    /// The whole current situation.
    #[default]
    Whole,
    /// The situation's nodes and, of its structures, only those it requires.
    Attended,
}

impl AttentionContent {
    /// Whether it is [`AttentionContent::Whole`].
    pub fn is_whole(&self) -> bool {
        *self == AttentionContent::Whole
    }
}

/// Named parameter sections of an agent file (`[params.<name>]`), which a graph's instance
/// names with `params = "<name>"`: each holds the fields of its kind's section.
pub type ParamSections = BTreeMap<String, BTreeMap<String, ParamValue>>;

/// A value of a named parameter section, as TOML writes it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ParamValue {
    /// `true` or `false`.
    Bool(bool),
    /// An integer.
    Integer(i64),
    /// A number.
    Float(f64),
    /// A string.
    String(String),
    /// A list.
    List(Vec<ParamValue>),
    /// A table.
    Table(BTreeMap<String, ParamValue>),
}

/// The Global Workspace's competition for consciousness.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GlobalWorkspaceConfig {
    /// A coalition wins only with at least this activation.
    pub activation_threshold: f64,
    /// Cycles after a broadcast during which no new broadcast happens.
    pub refractory_cycles: u32,
}

/// Procedural Memory: schemes recruited by the conscious broadcast.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProceduralMemoryConfig {
    /// The schemes (`[[procedural_memory.scheme]]`).
    #[serde(rename = "scheme")]
    pub schemes: Vec<SchemeConfig>,
}

/// A scheme: context → behaviour.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SchemeConfig {
    /// Scheme name.
    pub name: String,
    /// The context the broadcast content must match (node and structure names).
    #[serde(default)]
    pub context: Condition,
    /// The behaviour it instantiates.
    pub behaviour: String,
    /// Base-level activation of the scheme.
    pub base_activation: f64,
}

/// Action Selection.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActionSelectionConfig {
    /// A behaviour is selected only with at least this activation.
    pub selection_threshold: f64,
}

/// How the FSMs choose their commands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SelectionMode {
    /// ε-greedy over the rewards database; rewards update it.
    Learned,
    /// A uniformly random command of the FSM.
    Random,
    /// The FSM's handcoded rules; a random command where none matches.
    Handcoded,
}

/// The Sensory Motor System.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SmsConfig {
    /// The behaviour whose motor plan this FSM network executes.
    pub behaviour: String,
    /// FSM names from highest to lowest priority: each suppresses all after it.
    pub priority: Vec<String>,
    /// How commands are chosen.
    pub selection: SelectionMode,
    /// Discount γ of eq. (1).
    pub gamma: f64,
    /// Probability of a random command in the learned mode.
    pub epsilon: f64,
    /// Which of several commands with the same highest Q the learned mode takes.
    #[serde(default, skip_serializing_if = "TieBreak::is_random")]
    pub tie_break: TieBreak,
    /// Initial value of every Q entry.
    #[serde(default)]
    pub initial_q: f64,
    /// The learning-rate policy, shared by every FSM (each with its own errors database).
    /// Required when `selection = "learned"`, ignored otherwise.
    #[serde(default)]
    pub learning_rate: Option<LearningRateConfig>,
    /// Policy switches during the run (`[[sms.switch]]`), learned mode only.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub switch: Vec<SwitchConfig>,
    /// The FSMs by name (`[sms.fsm.<name>]`).
    pub fsm: BTreeMap<String, FsmConfig>,
}

/// How the learned mode breaks a tie between commands of the same highest Q.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TieBreak {
    /// Uniformly among them, one draw from the SMS's stream (the default).
    #[default]
    Random,
    /// The first of them in the FSM's command order; no draw.
    First,
}

impl TieBreak {
    /// Whether it is the default, [`TieBreak::Random`].
    pub fn is_random(&self) -> bool {
        *self == TieBreak::Random
    }
}

/// A learning-rate policy by its registered name, with its parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LearningRateConfig {
    /// Registered policy name (`constant`, `dynamic`, ...).
    pub policy: String,
    /// Whose memory a memory-based policy keeps (`dynamic`, `herzfeld`): one per FSM (the
    /// paper's, the default) or one per Q entry. Rejected by policies that keep no such memory.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scope: Option<Scope>,
    /// The policy's numeric parameters (`beta` for constant, `theta` for dynamic, ...); a
    /// flag may be written `true`/`false` (read as 1 and 0: `debiased = true`).
    #[serde(default, deserialize_with = "numbers_or_flags")]
    pub params: BTreeMap<String, f64>,
    /// `policy = "script"`: the Rhai file defining `fn beta(ctx)`, relative to the agent file
    /// that names it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub script: Option<String>,
    /// `policy = "script"`: the most operations one call may take (default 100000).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_operations: Option<u64>,
    /// `policy = "script"`: the script's text, read by the config loader from `script` (never
    /// written by hand). It travels with the config, so nodes on other hosts and replays of a
    /// recording need no script file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub script_source: Option<String>,
}

impl LearningRateConfig {
    /// The policy `policy` with its defaults: no scope, no params, no script.
    pub fn named(policy: &str) -> Self {
        Self {
            policy: policy.to_owned(),
            scope: None,
            params: BTreeMap::new(),
            script: None,
            max_operations: None,
            script_source: None,
        }
    }
}

/// Reads a policy's parameters: numbers, or `true`/`false` as 1 and 0 (a flag such as
/// `dynamic`'s `debiased`).
pub fn numbers_or_flags<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> Result<BTreeMap<String, f64>, D::Error> {
    let raw = BTreeMap::<String, NumberOrFlag>::deserialize(d)?;
    Ok(raw.into_iter().map(|(k, v)| (k, v.0)).collect())
}

/// A parameter's value: a number, or a flag read as 1 or 0.
struct NumberOrFlag(f64);

impl<'de> Deserialize<'de> for NumberOrFlag {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visit;
        impl serde::de::Visitor<'_> for Visit {
            type Value = NumberOrFlag;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a number (or true/false for a flag)")
            }
            fn visit_f64<E>(self, v: f64) -> Result<NumberOrFlag, E> {
                Ok(NumberOrFlag(v))
            }
            fn visit_i64<E>(self, v: i64) -> Result<NumberOrFlag, E> {
                Ok(NumberOrFlag(v as f64))
            }
            fn visit_u64<E>(self, v: u64) -> Result<NumberOrFlag, E> {
                Ok(NumberOrFlag(v as f64))
            }
            fn visit_bool<E>(self, v: bool) -> Result<NumberOrFlag, E> {
                Ok(NumberOrFlag(f64::from(u8::from(v))))
            }
        }
        d.deserialize_any(Visit)
    }
}

/// A change of learning-rate policy during a run: from the first update stamped at or after
/// (`trial`, `step`), the FSM `fsm` (every FSM if none) uses `learning_rate`, from fresh
/// state. Q and the FSM's errors database are kept.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SwitchConfig {
    /// Trial from which the new policy holds.
    pub trial: u32,
    /// Step (of the rewarded command) from which it holds; 0: the trial's start.
    #[serde(default)]
    pub step: u32,
    /// The FSM that switches; none: every FSM.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fsm: Option<String>,
    /// The new policy.
    pub learning_rate: LearningRateConfig,
}

/// The scope of a learning-rate policy's memory.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Scope {
    /// One memory per FSM (the paper's errors database).
    #[default]
    Fsm,
    /// One memory per Q entry (fsm, state, command).
    Entry,
}

impl Scope {
    /// The name as written in TOML.
    pub fn as_str(self) -> &'static str {
        match self {
            Scope::Fsm => "fsm",
            Scope::Entry => "entry",
        }
    }
}

/// One FSM of the priority network.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FsmConfig {
    /// Sensory bit that activates it (none: always active, the lowest layer).
    #[serde(default)]
    pub trigger: Option<String>,
    /// Steps it keeps control after its trigger drops.
    #[serde(default)]
    pub persistence_steps: u32,
    /// Sensory bits that make up its state (its rewards database is over these × commands).
    pub state_bits: Vec<String>,
    /// Commands it may issue (names from the world).
    pub commands: Vec<String>,
    /// Its immediate rewards.
    pub rewards: RewardSchedule,
    /// Rules for the handcoded mode.
    #[serde(default)]
    pub handcoded: Vec<HandcodedRule>,
}

/// An FSM's reward schedule: ordered rules, the first that matches gives the reward.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RewardSchedule {
    /// Reward when no rule matches.
    pub default: f64,
    /// Standard deviation of the Gaussian noise added to every reward this FSM earns, from
    /// a seeded stream of its own (default 0: none).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub noise_sd: f64,
    /// The rules (`[[sms.fsm.<name>.rewards.rule]]`).
    #[serde(default, rename = "rule")]
    pub rules: Vec<RewardRule>,
}

/// A reward rule over the executed command and the percepts that followed it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RewardRule {
    /// The executed command is one of these (empty: any command).
    #[serde(default)]
    pub commands: Vec<String>,
    /// The percepts that followed (broadcast content: node and structure names).
    #[serde(default)]
    pub when: Condition,
    /// The immediate reward.
    pub reward: f64,
}

/// A handcoded rule: in states matching `when` (current sensory bits), pick uniformly among
/// `choose`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HandcodedRule {
    /// Condition over the current sensory bits.
    #[serde(default)]
    pub when: Condition,
    /// Commands to choose from, uniformly.
    pub choose: Vec<String>,
}
