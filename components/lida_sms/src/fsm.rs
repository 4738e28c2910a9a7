//! One FSM of the network with its share of Sensory Motor Memory: its state bits, its commands,
//! its rewards database, its errors database, its learning-rate policy, its reward schedule and
//! its handcoded rules.

use crate::policy::{LearningRatePolicy, PolicyRegistry};
use crate::schedule::{CompiledHandcoded, CompiledSchedule, command_index};
use crate::{ErrorMemory, QTable};
use lida_core::config::{FsmConfig, LearningRateConfig};
use lida_core::{BitLayout, BitSet, FeatureNames, InvalidConfig};

/// The most state bits an FSM may declare (its dense rewards database has 2^bits rows).
pub const MAX_STATE_BITS: usize = 20;

/// An FSM and its memories.
#[derive(Debug)]
pub struct Fsm {
    /// Its name.
    pub name: String,
    /// Sensory bit indices that make up its state, in declared order (bit i of the state
    /// number is the i-th of these).
    pub state_bits: Vec<usize>,
    /// World command indices it may issue; Q columns follow this order.
    pub commands: Vec<usize>,
    /// Rewards database.
    pub q: QTable,
    /// Errors database.
    pub errors: ErrorMemory,
    /// Learning-rate policy (none unless the SMS learns).
    pub policy: Option<Box<dyn LearningRatePolicy>>,
    /// Reward schedule.
    pub schedule: CompiledSchedule,
    /// Handcoded rules.
    pub handcoded: CompiledHandcoded,
}

impl Fsm {
    /// Builds the FSM `name` whose config sits at `path`.
    #[allow(clippy::too_many_arguments)]
    pub fn build(
        path: &str,
        name: &str,
        config: &FsmConfig,
        layout: &BitLayout,
        structures: &[String],
        world_commands: &[&str],
        initial_q: f64,
        learning_rate: Option<&LearningRateConfig>,
        registry: &PolicyRegistry,
    ) -> Result<Self, InvalidConfig> {
        let state_bits = resolve_state_bits(path, config, layout)?;
        let commands = resolve_commands(path, config, world_commands)?;
        let percepts = FeatureNames {
            nodes: layout,
            structures,
        };
        let schedule = CompiledSchedule::compile(
            &format!("{path}.rewards"),
            &config.rewards,
            world_commands,
            percepts,
        )?;
        let dorsal = FeatureNames {
            nodes: layout,
            structures: &[],
        };
        let handcoded = CompiledHandcoded::compile(
            &format!("{path}.handcoded"),
            &config.handcoded,
            world_commands,
            &commands,
            dorsal,
        )?;
        let policy = learning_rate
            .map(|lr| registry.build(&lr.policy, &lr.params))
            .transpose()
            .map_err(|mut e| {
                e.path = format!("sms.learning_rate.{}", e.path);
                e
            })?;
        Ok(Self {
            name: name.to_owned(),
            q: QTable::new(1 << state_bits.len(), commands.len(), initial_q),
            state_bits,
            commands,
            errors: ErrorMemory::default(),
            policy,
            schedule,
            handcoded,
        })
    }

    /// This FSM's state number in `bits`.
    #[inline]
    pub fn state(&self, bits: BitSet) -> usize {
        self.state_bits
            .iter()
            .enumerate()
            .fold(0, |acc, (i, &bit)| acc | (usize::from(bits.get(bit)) << i))
    }
}

/// The sensory bit indices of the FSM's state (config at `path`), in declared order: at most
/// [`MAX_STATE_BITS`], each known to the layout and listed once.
fn resolve_state_bits(
    path: &str,
    config: &FsmConfig,
    layout: &BitLayout,
) -> Result<Vec<usize>, InvalidConfig> {
    if config.state_bits.len() > MAX_STATE_BITS {
        return Err(InvalidConfig::new(
            format!("{path}.state_bits"),
            format!(
                "{} bits declared, at most {MAX_STATE_BITS}",
                config.state_bits.len()
            ),
        ));
    }
    let mut state_bits = Vec::with_capacity(config.state_bits.len());
    for (i, bit) in config.state_bits.iter().enumerate() {
        let index = layout.index_of(bit).ok_or_else(|| {
            InvalidConfig::unknown(
                format!("{path}.state_bits[{i}]"),
                "sensory bit",
                bit,
                layout.names().iter().map(String::as_str),
            )
        })?;
        if state_bits.contains(&index) {
            return Err(InvalidConfig::new(
                format!("{path}.state_bits[{i}]"),
                format!("`{bit}` listed twice"),
            ));
        }
        state_bits.push(index);
    }
    Ok(state_bits)
}

/// The world command indices the FSM (config at `path`) may issue, in declared order: at
/// least one, each a world command and listed once.
fn resolve_commands(
    path: &str,
    config: &FsmConfig,
    world_commands: &[&str],
) -> Result<Vec<usize>, InvalidConfig> {
    if config.commands.is_empty() {
        return Err(InvalidConfig::new(
            format!("{path}.commands"),
            "an FSM needs at least one command",
        ));
    }
    let mut commands = Vec::with_capacity(config.commands.len());
    for (i, c) in config.commands.iter().enumerate() {
        let index = command_index(format!("{path}.commands[{i}]"), c, world_commands)?;
        if commands.contains(&index) {
            return Err(InvalidConfig::new(
                format!("{path}.commands[{i}]"),
                format!("`{c}` listed twice"),
            ));
        }
        commands.push(index);
    }
    Ok(commands)
}
