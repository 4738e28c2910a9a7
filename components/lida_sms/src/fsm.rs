//! One FSM of the network with its share of Sensory Motor Memory: its state bits, its commands,
//! its rewards database, its errors database, its learning-rate policy, its reward schedule and
//! its handcoded rules.

use crate::errors::EntryHistory;
use crate::noise::RewardNoise;
use crate::policy::{
    Entries, LearningRatePolicy, PolicyError, PolicyProblem, PolicyRegistry, Rate, UpdateContext,
};
use crate::rewards::QStep;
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
    /// Each entry's errors and visits (what a policy may see of the entry).
    pub entries: Entries<EntryHistory>,
    /// Learning-rate policy (none unless the SMS learns).
    pub policy: Option<Box<dyn LearningRatePolicy>>,
    /// Reward schedule.
    pub schedule: CompiledSchedule,
    /// Noise on its rewards (none by default).
    pub noise: RewardNoise,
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
        seed: u64,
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
        let noise = RewardNoise::new(
            &format!("{path}.rewards.noise_sd"),
            name,
            config.rewards.noise_sd,
            seed,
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
            .map(|lr| registry.build(lr))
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
            entries: Entries::default(),
            policy,
            schedule,
            noise,
            handcoded,
        })
    }

    /// One reward update (eq. 1) of the entry (`state`, `local_command`): asks the policy for
    /// β (0 without one) and checks it, applies Q ← Q + β·δ, and adds δ to the FSM's and the
    /// entry's error memories. A β that is not finite in [0, 1] changes nothing and is an error.
    pub fn learn(&mut self, t: &Transition<'_>) -> Result<Learned, PolicyError> {
        let (x, m) = (t.state, t.local_command);
        let (q_before, max_next_q, delta) = self.q.error(x, m, t.reward, t.next_state, t.gamma);
        let entry = (x * self.q.commands() + m) as u64;
        let history = *self.entries.get_or(entry, EntryHistory::default);
        let ctx = UpdateContext {
            fsm: &self.name,
            state: x as u64,
            command: t.command,
            entry,
            reward: t.reward,
            q_before,
            max_next_q,
            gamma: t.gamma,
            delta,
            fsm_memory: self.errors,
            entry_memory: history.errors,
            visits: history.visits,
            trial: t.trial,
            step: t.step,
            x: 1.0,
            x_norm_sq: 1.0,
        };
        // The name after the rate: a remote policy's is the one its server's reply gave.
        let (policy, rate) = match self.policy.as_mut() {
            Some(p) => {
                let rate = p.rate(&ctx).map_err(PolicyProblem::Failed);
                (p.name().to_owned(), rate)
            }
            None => (NO_POLICY.to_owned(), Ok(Rate::with_fsm_memory(0.0, &ctx))),
        };
        let rate = rate.and_then(|rate| {
            if (0.0..=1.0).contains(&rate.beta) {
                Ok(rate)
            } else {
                Err(PolicyProblem::OutOfRange(rate.beta))
            }
        });
        let rate = rate.map_err(|problem| PolicyError {
            policy: policy.clone(),
            fsm: self.name.clone(),
            trial: t.trial,
            step: t.step,
            problem,
        })?;
        let q_after = q_before + rate.beta * delta;
        self.q.set(x, m, q_after);
        self.errors.record(delta);
        let history = self.entries.get_or(entry, EntryHistory::default);
        history.errors.record(delta);
        history.visits += 1;
        Ok(Learned {
            step: QStep {
                q_before,
                max_next_q,
                delta,
                q_after,
            },
            rate,
            visits: ctx.visits,
            policy,
        })
    }

    /// Replaces the learning-rate policy: the new one starts from fresh state; Q and the
    /// errors database are kept.
    pub fn set_policy(&mut self, policy: Box<dyn LearningRatePolicy>) {
        self.policy = Some(policy);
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

/// The policy name in the trace of an FSM without a policy (never in the learned mode).
pub const NO_POLICY: &str = "none";

/// One transition to learn from: the entry, the reward and where it led, with the stamp.
#[derive(Clone, Copy, Debug)]
pub struct Transition<'a> {
    /// State when the command was chosen.
    pub state: usize,
    /// The command's index among the FSM's commands.
    pub local_command: usize,
    /// The command's name.
    pub command: &'a str,
    /// Immediate reward.
    pub reward: f64,
    /// State in the percepts that followed.
    pub next_state: usize,
    /// Discount γ.
    pub gamma: f64,
    /// Trial of the update.
    pub trial: u32,
    /// Step of the rewarded command.
    pub step: u32,
}

/// What [`Fsm::learn`] did.
#[derive(Clone, Debug, PartialEq)]
pub struct Learned {
    /// The Q update.
    pub step: QStep,
    /// β and the memory it came from.
    pub rate: Rate,
    /// The entry's earlier updates.
    pub visits: u64,
    /// The policy's name.
    pub policy: String,
}
