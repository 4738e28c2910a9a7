//! Learning-rate policy switches during a run: declared ones (`[[sms.switch]]`, each at a
//! stamp) and live ones (asked for while the run goes, applied at the next update). A switch
//! gives the FSM (or every FSM) a new policy from fresh state; Q and the errors database stay.
//!
//! A switch holds from the first update stamped at or after its (trial, step), the stamp of an
//! update being its trial and the step of the rewarded command. A live switch is applied at the
//! next update and reported ([`AppliedSwitch`]) with that update's stamp, so a replay that
//! declares it there reproduces the run.

use crate::fsm::Fsm;
use crate::policy::{PolicyError, PolicyFailure, PolicyProblem, PolicyRegistry};
use lida_core::InvalidConfig;
use lida_core::config::{LearningRateConfig, SwitchConfig};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, VecDeque};

/// Where a switch came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SwitchSource {
    /// `[[sms.switch]]` in the agent config.
    Declared,
    /// Asked for during the run (`lida policy set`).
    Live,
}

/// A switch that took effect.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AppliedSwitch {
    /// Trial of the first update under the new policy.
    pub trial: u32,
    /// Step (of the rewarded command) of that update.
    pub step: u32,
    /// The FSM that switched; none: every FSM.
    pub fsm: Option<String>,
    /// The new policy.
    pub learning_rate: LearningRateConfig,
    /// Declared or live.
    pub source: SwitchSource,
    /// The id of the live request (what `lida policy set` waits for).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub request: Option<String>,
}

impl AppliedSwitch {
    /// The switch to declare in a replay of a run where this one was applied.
    pub fn as_declared(&self) -> SwitchConfig {
        SwitchConfig {
            trial: self.trial,
            step: self.step,
            fsm: self.fsm.clone(),
            learning_rate: self.learning_rate.clone(),
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct Pending {
    at: (u32, u32),
    fsm: Option<String>,
    learning_rate: LearningRateConfig,
    source: SwitchSource,
    request: Option<String>,
}

/// The switches of one SMS: declared ones in stamp order, live ones in arrival order.
#[derive(Debug)]
pub struct Switches {
    registry: PolicyRegistry,
    declared: VecDeque<Pending>,
    /// How many declared switches the config has (those applied are popped off `declared`).
    declared_total: usize,
    live: Vec<Pending>,
    /// Live switches of a rerun part, due at their stamps (see [`SwitchesState::replay_live`]).
    replayed: VecDeque<Pending>,
    applied: Vec<AppliedSwitch>,
    /// The policy each switched FSM is under now, by FSM name.
    in_force: BTreeMap<String, LearningRateConfig>,
    /// Every declared switch, in stamp order (to restore `declared` from a count).
    all_declared: Vec<Pending>,
}

/// What of the switches lasts across trials (part of [`crate::checkpoint::SmsState`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SwitchesState {
    /// Declared switches applied so far.
    declared_applied: usize,
    /// Live switches asked for and not applied yet.
    live: Vec<Pending>,
    /// Live switches to apply again at the stamps they took effect at, in stamp order: those
    /// of a part of the run that a rewind reruns ([`SwitchesState::replay_live`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    replayed: Vec<Pending>,
}

impl SwitchesState {
    /// Has the live switch `applied` (taken effect in a part of the run a rewind reruns)
    /// apply again at its stamp, where it took effect the first time, so that the rerun is
    /// the run. A switch already waiting to be replayed is not added twice.
    pub fn replay_live(&mut self, applied: &AppliedSwitch) {
        let pending = Pending {
            at: (applied.trial, applied.step),
            fsm: applied.fsm.clone(),
            learning_rate: applied.learning_rate.clone(),
            source: SwitchSource::Live,
            request: applied.request.clone(),
        };
        if !self.replayed.contains(&pending) {
            self.replayed.push(pending);
            // Stable: switches at one stamp apply in the order they did.
            self.replayed.sort_by_key(|p| p.at);
        }
    }
}

impl Switches {
    /// Checks the declared switches (at `sms.switch[i]`) against `fsms` and builds each policy
    /// once; keeps `registry` to build them when they apply.
    pub fn new(
        declared: &[SwitchConfig],
        fsms: &[Fsm],
        registry: &PolicyRegistry,
    ) -> Result<Self, InvalidConfig> {
        let mut pending = Vec::with_capacity(declared.len());
        for (i, switch) in declared.iter().enumerate() {
            let path = format!("sms.switch[{i}]");
            check(
                &path,
                switch.fsm.as_deref(),
                &switch.learning_rate,
                fsms,
                registry,
            )?;
            pending.push(Pending {
                at: (switch.trial, switch.step),
                fsm: switch.fsm.clone(),
                learning_rate: switch.learning_rate.clone(),
                source: SwitchSource::Declared,
                request: None,
            });
        }
        // Stable: switches at one stamp apply in the order written.
        pending.sort_by_key(|p| p.at);
        Ok(Self {
            registry: registry.clone(),
            declared_total: pending.len(),
            all_declared: pending.clone(),
            declared: pending.into(),
            live: Vec::new(),
            replayed: VecDeque::new(),
            applied: Vec::new(),
            in_force: BTreeMap::new(),
        })
    }

    /// The registry switched policies are built from.
    pub fn registry(&self) -> &PolicyRegistry {
        &self.registry
    }

    /// The policy each switched FSM is under now, by FSM name.
    pub fn in_force(&self) -> &BTreeMap<String, LearningRateConfig> {
        &self.in_force
    }

    /// What lasts across trials.
    pub fn state(&self) -> SwitchesState {
        SwitchesState {
            declared_applied: self.declared_total - self.declared.len(),
            live: self.live.clone(),
            replayed: self.replayed.iter().cloned().collect(),
        }
    }

    /// Puts a [`Self::state`] of switches built from the same config back; the FSMs'
    /// policies are the caller's (`in_force` is set from them by [`Self::restore_in_force`]).
    pub fn restore(&mut self, state: &SwitchesState) -> Result<(), String> {
        if state.declared_applied > self.all_declared.len() {
            return Err(format!(
                "{} declared switches applied, the config has {}",
                state.declared_applied,
                self.all_declared.len()
            ));
        }
        self.declared = self.all_declared[state.declared_applied..]
            .iter()
            .cloned()
            .collect();
        self.live.clone_from(&state.live);
        self.replayed = state.replayed.iter().cloned().collect();
        self.applied.clear();
        self.in_force.clear();
        Ok(())
    }

    /// Says that FSM `fsm` is under `config` (after a restore).
    pub fn restore_in_force(&mut self, fsm: &str, config: LearningRateConfig) {
        self.in_force.insert(fsm.to_owned(), config);
    }

    /// Queues a live switch for the next update, after checking it as a declared one is.
    pub fn request(
        &mut self,
        fsm: Option<&str>,
        learning_rate: LearningRateConfig,
        request: Option<String>,
        fsms: &[Fsm],
    ) -> Result<(), InvalidConfig> {
        check("", fsm, &learning_rate, fsms, &self.registry)?;
        self.live.push(Pending {
            at: (0, 0),
            fsm: fsm.map(str::to_owned),
            learning_rate,
            source: SwitchSource::Live,
            request,
        });
        Ok(())
    }

    /// Applies to `fsms` every declared switch due at the update stamped (`trial`, `step`),
    /// then every live one.
    pub fn apply_due(
        &mut self,
        trial: u32,
        step: u32,
        fsms: &mut [Fsm],
    ) -> Result<(), PolicyError> {
        while self.declared.front().is_some_and(|p| p.at <= (trial, step)) {
            if let Some(p) = self.declared.pop_front() {
                self.apply(p, trial, step, fsms)?;
            }
        }
        while self.replayed.front().is_some_and(|p| p.at <= (trial, step)) {
            if let Some(p) = self.replayed.pop_front() {
                self.apply(p, trial, step, fsms)?;
            }
        }
        for p in std::mem::take(&mut self.live) {
            self.apply(p, trial, step, fsms)?;
        }
        Ok(())
    }

    fn apply(
        &mut self,
        p: Pending,
        trial: u32,
        step: u32,
        fsms: &mut [Fsm],
    ) -> Result<(), PolicyError> {
        for fsm in fsms
            .iter_mut()
            .filter(|f| p.fsm.as_ref().is_none_or(|name| *name == f.name))
        {
            let policy = self
                .registry
                .build(&p.learning_rate)
                .map_err(|e| PolicyError {
                    policy: p.learning_rate.policy.clone(),
                    fsm: fsm.name.clone(),
                    trial,
                    step,
                    problem: PolicyProblem::Failed(PolicyFailure::new(format!("switching: {e}"))),
                })?;
            fsm.set_policy(policy);
            self.in_force
                .insert(fsm.name.clone(), p.learning_rate.clone());
        }
        self.applied.push(AppliedSwitch {
            trial,
            step,
            fsm: p.fsm,
            learning_rate: p.learning_rate,
            source: p.source,
            request: p.request,
        });
        Ok(())
    }

    /// The switches applied since the last call.
    pub fn take_applied(&mut self) -> Vec<AppliedSwitch> {
        std::mem::take(&mut self.applied)
    }
}

/// Checks a switch (config at `path`): a known FSM, a policy that builds.
fn check(
    path: &str,
    fsm: Option<&str>,
    learning_rate: &LearningRateConfig,
    fsms: &[Fsm],
    registry: &PolicyRegistry,
) -> Result<(), InvalidConfig> {
    let at = |field: &str| {
        if path.is_empty() {
            field.to_owned()
        } else {
            format!("{path}.{field}")
        }
    };
    if let Some(name) = fsm
        && !fsms.iter().any(|f| f.name == name)
    {
        let names = fsms.iter().map(|f| f.name.as_str());
        return Err(InvalidConfig::unknown(at("fsm"), "FSM", name, names));
    }
    registry.build(learning_rate).map(drop).map_err(|mut e| {
        e.path = at(&format!("learning_rate.{}", e.path));
        e
    })
}

/// A live switch as asked for on the bus (`lida policy set`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SwitchRequest {
    /// An id the asker picks, echoed in the report.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub request: Option<String>,
    /// The FSM to switch; none: every FSM.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fsm: Option<String>,
    /// The new policy (a script's text in `script_source`).
    pub learning_rate: LearningRateConfig,
}

/// A live switch the SMS refused, and why.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SwitchRejected {
    /// The request's id.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub request: Option<String>,
    /// What is wrong with it.
    pub error: String,
}
