//! The Sensory Motor System as one module: it executes the selected behaviour's motor plan
//! (the FSM priority network) on the dorsal stream's bits, and learns when the conscious
//! broadcast arrives.
//!
//! Per cycle k: (1) if a broadcast arrived, the command of the step before the broadcast's
//! own is rewarded from the broadcast content (the percepts it led to) by the FSM that issued
//! it, and that FSM's rewards and errors databases are updated (learned mode). In lockstep
//! the broadcast is of step k and rewards the command of cycle k−1; free-running it may be
//! older (`pending.rs`). A command whose broadcast never comes is dropped and counted: no
//! broadcast, no update. (2) If the cycle is not the trial's closing one, the network picks
//! the FSM in control and that FSM chooses a command.

use crate::fsm::{Fsm, Transition};
use crate::network::{Layer, PriorityNetwork};
use crate::pending::{Pending, PendingCommands};
use crate::policy::{PolicyError, PolicyRegistry};
use crate::switch::{AppliedSwitch, Switches};
use lida_core::config::{FsmConfig, LearningRateConfig, SelectionMode, SmsConfig, TieBreak};
use lida_core::{
    Behaviour, BitLayout, BitSet, Broadcast, Component, InvalidConfig, MotorCommand, RewardEvent,
    RewardUpdate, SensoryData, Stamp, derive_seed,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Name of the SMS component (key expressions, random stream).
pub const NAME: &str = "sms";

/// Inputs of one cycle.
#[derive(Clone, Copy, Debug)]
pub struct SmsInput<'a> {
    /// The cycle (its inputs' stamp).
    pub stamp: &'a Stamp,
    /// Sensory Memory's bits (dorsal stream).
    pub dorsal: &'a SensoryData,
    /// The conscious broadcast of this cycle, if any.
    pub broadcast: Option<&'a Broadcast>,
    /// The broadcast's own stamp: the cycle's in lockstep, older when free-running.
    pub broadcast_stamp: &'a Stamp,
    /// The behaviour Action Selection sent this cycle, if any.
    pub behaviour: Option<&'a Behaviour>,
}

/// Outputs of one cycle.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SmsOutput {
    /// The motor command for the environment (none on a closing cycle or with no behaviour).
    pub command: Option<MotorCommand>,
    /// The reward obtained by the previous command, if a broadcast cued it.
    pub reward: Option<RewardEvent>,
}

/// Counters over the whole run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct SmsStats {
    /// Rewards computed (one per broadcast that found a pending command).
    pub rewards: u64,
    /// Q updates made (learned mode).
    pub updates: u64,
    /// Pending commands dropped because no broadcast of the step after theirs came.
    pub missed: u64,
}

/// The Sensory Motor System.
#[derive(Debug)]
pub struct SensoryMotorSystem {
    fsms: Vec<Fsm>,
    network: PriorityNetwork,
    mode: SelectionMode,
    gamma: f64,
    epsilon: f64,
    tie_break: TieBreak,
    behaviour: String,
    command_names: Vec<String>,
    executing: bool,
    pending: PendingCommands,
    seed: u64,
    rng: ChaCha8Rng,
    stats: SmsStats,
    switches: Switches,
}

impl SensoryMotorSystem {
    /// Builds the SMS from its config. `structures` are the agent's structure names (usable in
    /// reward rules), `world_commands` the world's command names. Errors carry config paths.
    pub fn new(
        config: &SmsConfig,
        layout: &BitLayout,
        structures: &[String],
        world_commands: &[&str],
        registry: &PolicyRegistry,
        seed: u64,
    ) -> Result<Self, InvalidConfig> {
        if config.priority.is_empty() {
            return Err(InvalidConfig::new(
                "sms.priority",
                "the FSM network is empty",
            ));
        }
        let learning_rate = match (config.selection, &config.learning_rate) {
            (SelectionMode::Learned, None) => {
                return Err(InvalidConfig::new(
                    "sms.learning_rate",
                    "required when selection = \"learned\"",
                ));
            }
            (SelectionMode::Learned, Some(lr)) => Some(lr),
            _ => None,
        };
        let (fsms, layers) = build_fsms(
            config,
            layout,
            structures,
            world_commands,
            learning_rate,
            registry,
            seed,
        )?;
        check_parameters(config)?;
        if config.selection != SelectionMode::Learned && !config.switch.is_empty() {
            return Err(InvalidConfig::new(
                "sms.switch[0]",
                "learning-rate switches need selection = \"learned\"",
            ));
        }
        let switches = Switches::new(&config.switch, &fsms, registry)?;
        Ok(Self {
            fsms,
            network: PriorityNetwork::new(layers),
            mode: config.selection,
            gamma: config.gamma,
            epsilon: config.epsilon,
            tie_break: config.tie_break,
            behaviour: config.behaviour.clone(),
            command_names: world_commands.iter().map(|c| c.to_string()).collect(),
            executing: false,
            pending: PendingCommands::default(),
            seed,
            rng: ChaCha8Rng::seed_from_u64(derive_seed(seed, NAME, 0)),
            stats: SmsStats::default(),
            switches,
        })
    }

    /// The FSMs in priority order.
    pub fn fsms(&self) -> &[Fsm] {
        &self.fsms
    }

    /// Index of the FSM called `name`.
    pub fn fsm_index(&self, name: &str) -> Option<usize> {
        self.fsms.iter().position(|f| f.name == name)
    }

    /// Counters so far.
    pub fn stats(&self) -> SmsStats {
        self.stats
    }

    /// Sets the counters (a restored checkpoint's).
    pub(crate) fn set_stats(&mut self, stats: SmsStats) {
        self.stats = stats;
    }

    /// The FSMs, to restore their memories.
    pub(crate) fn fsms_mut(&mut self) -> &mut [Fsm] {
        &mut self.fsms
    }

    /// The policy switches.
    pub(crate) fn switches(&self) -> &Switches {
        &self.switches
    }

    /// The policy switches, to restore them.
    pub(crate) fn switches_mut(&mut self) -> &mut Switches {
        &mut self.switches
    }

    /// Asks for a live policy switch of `fsm` (every FSM if none), applied at the next update
    /// (learned mode). Errors name the field of `learning_rate` that is wrong, or `fsm`.
    pub fn request_switch(
        &mut self,
        fsm: Option<&str>,
        learning_rate: LearningRateConfig,
        request: Option<String>,
    ) -> Result<(), InvalidConfig> {
        if self.mode != SelectionMode::Learned {
            return Err(InvalidConfig::new(
                "learning_rate",
                "this SMS does not learn (selection is not \"learned\")",
            ));
        }
        self.switches
            .request(fsm, learning_rate, request, &self.fsms)
    }

    /// The policy switches applied since the last call, declared and live.
    pub fn take_applied_switches(&mut self) -> Vec<AppliedSwitch> {
        self.switches.take_applied()
    }

    fn learn(
        &mut self,
        broadcast_stamp: &Stamp,
        broadcast: &Broadcast,
    ) -> Result<Option<RewardEvent>, PolicyError> {
        let (pending, dropped) = self.pending.take_for(broadcast_stamp);
        self.stats.missed += dropped;
        let Some(pending) = pending else {
            return Ok(None);
        };
        let fsm = &mut self.fsms[pending.fsm];
        let command = fsm.commands[pending.local_command];
        let content = &broadcast.content;
        let reward = fsm
            .schedule
            .reward(command, content.nodes, content.structures);
        let reward = fsm.noise.perturb(reward);
        self.stats.rewards += 1;
        let update = if self.mode == SelectionMode::Learned {
            let (trial, step) = (pending.stamp.trial, pending.stamp.step);
            self.switches.apply_due(trial, step, &mut self.fsms)?;
            let fsm = &mut self.fsms[pending.fsm];
            let next_state = fsm.state(content.nodes);
            let transition = Transition {
                state: pending.state,
                local_command: pending.local_command,
                command: &self.command_names[command],
                reward,
                next_state,
                gamma: self.gamma,
                trial,
                step: pending.stamp.step,
            };
            let learned = fsm.learn(&transition)?;
            self.stats.updates += 1;
            Some(RewardUpdate {
                trial: transition.trial,
                step: transition.step,
                fsm: fsm.name.clone(),
                state: pending.state as u64,
                command: transition.command.to_owned(),
                reward,
                next_state: next_state as u64,
                q_before: learned.step.q_before,
                max_next_q: learned.step.max_next_q,
                delta: learned.step.delta,
                beta: learned.rate.beta,
                n: learned.rate.n,
                s: learned.rate.s,
                q_after: learned.step.q_after,
                policy: learned.policy,
                visits: learned.visits,
            })
        } else {
            None
        };
        Ok(Some(RewardEvent {
            fsm: pending.fsm,
            reward,
            update,
            codelet: Some(broadcast.codelet.clone()),
        }))
    }

    fn choose(&mut self, fsm: usize, bits: BitSet, state: usize) -> usize {
        let fsm = &self.fsms[fsm];
        let n = fsm.commands.len();
        match self.mode {
            SelectionMode::Random => self.rng.random_range(0..n),
            SelectionMode::Handcoded => match fsm.handcoded.candidates(bits) {
                Some(choose) => choose[self.rng.random_range(0..choose.len())],
                None => self.rng.random_range(0..n),
            },
            SelectionMode::Learned => {
                let explore = self.rng.random::<f64>() < self.epsilon;
                if explore {
                    return self.rng.random_range(0..n);
                }
                let row = fsm.q.row(state);
                let best = fsm.q.max(state);
                let ties = row.iter().filter(|&&q| q == best).count();
                // "first" takes no draw; "random" draws only for a real tie (as it always did).
                let pick = match self.tie_break {
                    TieBreak::Random if ties > 1 => self.rng.random_range(0..ties),
                    _ => 0,
                };
                row.iter()
                    .enumerate()
                    .filter(|(_, q)| **q == best)
                    .nth(pick)
                    .map_or(0, |(i, _)| i)
            }
        }
    }
}

/// The FSMs named in `config.priority`, in that order, each with its layer of the priority
/// network (trigger bit and persistence). The lowest-priority FSM must have no trigger, so
/// that some FSM is always in control.
fn build_fsms(
    config: &SmsConfig,
    layout: &BitLayout,
    structures: &[String],
    world_commands: &[&str],
    learning_rate: Option<&LearningRateConfig>,
    registry: &PolicyRegistry,
    seed: u64,
) -> Result<(Vec<Fsm>, Vec<Layer>), InvalidConfig> {
    let mut fsms = Vec::with_capacity(config.priority.len());
    let mut layers = Vec::with_capacity(config.priority.len());
    for (i, name) in config.priority.iter().enumerate() {
        if config.priority[..i].contains(name) {
            return Err(InvalidConfig::new(
                format!("sms.priority[{i}]"),
                format!("`{name}` listed twice"),
            ));
        }
        let fsm_config = config.fsm.get(name).ok_or_else(|| {
            InvalidConfig::unknown(
                format!("sms.priority[{i}]"),
                "FSM",
                name,
                config.fsm.keys().map(String::as_str),
            )
        })?;
        let path = format!("sms.fsm.{name}");
        let trigger = trigger_bit(&path, fsm_config, layout)?;
        layers.push(Layer::new(trigger, fsm_config.persistence_steps));
        fsms.push(Fsm::build(
            &path,
            name,
            fsm_config,
            layout,
            structures,
            world_commands,
            config.initial_q,
            learning_rate,
            registry,
            seed,
        )?);
    }
    if layers.last().is_some_and(|l| l.trigger.is_some()) {
        let last = &config.priority[config.priority.len() - 1];
        return Err(InvalidConfig::new(
            format!("sms.fsm.{last}.trigger"),
            "the lowest-priority FSM must have no trigger, so that some FSM is always in control",
        ));
    }
    Ok((fsms, layers))
}

/// The sensory bit index of the FSM's trigger (config at `path`), if it has one.
fn trigger_bit(
    path: &str,
    fsm_config: &FsmConfig,
    layout: &BitLayout,
) -> Result<Option<usize>, InvalidConfig> {
    let Some(bit) = &fsm_config.trigger else {
        return Ok(None);
    };
    layout.index_of(bit).map(Some).ok_or_else(|| {
        InvalidConfig::unknown(
            format!("{path}.trigger"),
            "sensory bit",
            bit,
            layout.names().iter().map(String::as_str),
        )
    })
}

/// The SMS's scalar parameters: discount and exploration rates in [0, 1], a finite initial Q.
fn check_parameters(config: &SmsConfig) -> Result<(), InvalidConfig> {
    if !(0.0..=1.0).contains(&config.gamma) {
        return Err(InvalidConfig::new(
            "sms.gamma",
            format!("must lie in [0, 1], got {}", config.gamma),
        ));
    }
    if !(0.0..=1.0).contains(&config.epsilon) {
        return Err(InvalidConfig::new(
            "sms.epsilon",
            format!("must lie in [0, 1], got {}", config.epsilon),
        ));
    }
    if !config.initial_q.is_finite() {
        return Err(InvalidConfig::new("sms.initial_q", "must be finite"));
    }
    Ok(())
}

impl Component for SensoryMotorSystem {
    type Input<'a> = SmsInput<'a>;
    /// The cycle's output, or the policy's invalid β that stops the run.
    type Output = Result<SmsOutput, PolicyError>;

    fn name(&self) -> &'static str {
        NAME
    }

    fn start_trial(&mut self, trial: u32) {
        self.network.reset();
        self.stats.missed += self.pending.clear();
        self.executing = false;
        self.rng = ChaCha8Rng::seed_from_u64(derive_seed(self.seed, NAME, trial));
        for fsm in &mut self.fsms {
            fsm.noise.start_trial(self.seed, trial);
        }
    }

    fn process(&mut self, input: SmsInput<'_>) -> Result<SmsOutput, PolicyError> {
        let reward = match input.broadcast {
            Some(broadcast) => self.learn(input.broadcast_stamp, broadcast)?,
            None => None,
        };
        if let Some(b) = input.behaviour
            && b.name == self.behaviour
        {
            self.executing = true;
        }
        let stamp = input.stamp;
        if stamp.closing {
            self.stats.missed += self.pending.clear();
        }
        if stamp.closing || !self.executing {
            return Ok(SmsOutput {
                command: None,
                reward,
            });
        }
        let bits = input.dorsal.bits;
        let Some(fsm) = self.network.step(bits) else {
            return Ok(SmsOutput {
                command: None,
                reward,
            });
        };
        let state = self.fsms[fsm].state(bits);
        let local_command = self.choose(fsm, bits, state);
        self.stats.missed += self.pending.push(Pending {
            stamp: stamp.clone(),
            fsm,
            state,
            local_command,
        });
        Ok(SmsOutput {
            command: Some(MotorCommand {
                command: self.fsms[fsm].commands[local_command],
                fsm,
            }),
            reward,
        })
    }
}

#[cfg(test)]
mod tests;
