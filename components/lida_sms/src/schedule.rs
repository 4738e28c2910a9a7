//! Reward schedules and handcoded rules of an FSM, compiled from the agent config against the
//! world's command names and the agent's feature names.

use lida_core::config::{HandcodedRule, RewardSchedule};
use lida_core::{BitSet, CompiledCondition, FeatureNames, InvalidConfig};

/// Resolves a command name against the world's commands.
pub(crate) fn command_index(
    path: String,
    name: &str,
    world_commands: &[&str],
) -> Result<usize, InvalidConfig> {
    world_commands
        .iter()
        .position(|c| *c == name)
        .ok_or_else(|| {
            InvalidConfig::unknown(path, "command", name, world_commands.iter().copied())
        })
}

/// One compiled reward rule.
#[derive(Clone, Debug)]
struct CompiledRewardRule {
    /// World command indices the rule applies to; `None`: every command.
    commands: Option<BitSet>,
    when: CompiledCondition,
    reward: f64,
}

/// An FSM's reward schedule: ordered rules over the executed command and the percepts that
/// followed; the first match wins, else the default.
#[derive(Clone, Debug)]
pub struct CompiledSchedule {
    rules: Vec<CompiledRewardRule>,
    default: f64,
}

impl CompiledSchedule {
    /// Compiles `schedule` (found at `path` in the agent config).
    pub fn compile(
        path: &str,
        schedule: &RewardSchedule,
        world_commands: &[&str],
        names: FeatureNames<'_>,
    ) -> Result<Self, InvalidConfig> {
        let mut rules = Vec::with_capacity(schedule.rules.len());
        for (i, rule) in schedule.rules.iter().enumerate() {
            let rule_path = format!("{path}.rule[{i}]");
            let commands = if rule.commands.is_empty() {
                None
            } else {
                let mut mask = BitSet::EMPTY;
                for (j, name) in rule.commands.iter().enumerate() {
                    mask.set(
                        command_index(format!("{rule_path}.commands[{j}]"), name, world_commands)?,
                        true,
                    );
                }
                Some(mask)
            };
            let when = CompiledCondition::compile(&rule.when, names)
                .map_err(|e| e.at(&format!("{rule_path}.when"), names))?;
            if !rule.reward.is_finite() {
                return Err(InvalidConfig::new(
                    format!("{rule_path}.reward"),
                    "must be finite",
                ));
            }
            rules.push(CompiledRewardRule {
                commands,
                when,
                reward: rule.reward,
            });
        }
        if !schedule.default.is_finite() {
            return Err(InvalidConfig::new(
                format!("{path}.default"),
                "must be finite",
            ));
        }
        Ok(Self {
            rules,
            default: schedule.default,
        })
    }

    /// The immediate reward for world command `command` followed by these percepts.
    #[inline]
    pub fn reward(&self, command: usize, nodes: BitSet, structures: BitSet) -> f64 {
        self.rules
            .iter()
            .find(|r| r.commands.is_none_or(|m| m.get(command)) && r.when.holds(nodes, structures))
            .map_or(self.default, |r| r.reward)
    }
}

/// Handcoded command choice: the first rule whose condition holds in the current sensory
/// bits picks uniformly among its commands; otherwise a uniformly random command.
#[derive(Clone, Debug)]
pub struct CompiledHandcoded {
    rules: Vec<(CompiledCondition, Vec<usize>)>,
}

impl CompiledHandcoded {
    /// Compiles `rules` (at `path`); `fsm_commands` are the world indices this FSM may issue.
    pub fn compile(
        path: &str,
        rules: &[HandcodedRule],
        world_commands: &[&str],
        fsm_commands: &[usize],
        names: FeatureNames<'_>,
    ) -> Result<Self, InvalidConfig> {
        let mut out = Vec::with_capacity(rules.len());
        for (i, rule) in rules.iter().enumerate() {
            let rule_path = format!("{path}[{i}]");
            let when = CompiledCondition::compile(&rule.when, names)
                .map_err(|e| e.at(&format!("{rule_path}.when"), names))?;
            if rule.choose.is_empty() {
                return Err(InvalidConfig::new(
                    format!("{rule_path}.choose"),
                    "needs at least one command",
                ));
            }
            let mut choose = Vec::with_capacity(rule.choose.len());
            for (j, name) in rule.choose.iter().enumerate() {
                let cpath = format!("{rule_path}.choose[{j}]");
                let world = command_index(cpath.clone(), name, world_commands)?;
                let local = fsm_commands
                    .iter()
                    .position(|&c| c == world)
                    .ok_or_else(|| {
                        InvalidConfig::unknown(
                            cpath,
                            "command of this FSM",
                            name,
                            fsm_commands.iter().map(|&c| world_commands[c]),
                        )
                    })?;
                choose.push(local);
            }
            out.push((when, choose));
        }
        Ok(Self { rules: out })
    }

    /// The candidate local commands for these bits, or `None` for "any command".
    #[inline]
    pub fn candidates(&self, bits: BitSet) -> Option<&[usize]> {
        self.rules
            .iter()
            .find(|(when, _)| when.holds(bits, BitSet::EMPTY))
            .map(|(_, choose)| choose.as_slice())
    }
}
