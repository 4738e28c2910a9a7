//! The SMS's state that lasts across trials, as one serde value: each FSM's rewards and errors
//! databases, its entries' histories and its learning-rate policy (which policy is in force
//! after switches, and that policy's own state), the run's counters, and the switches still
//! to come. Taken at the start of a trial ([`SensoryMotorSystem::checkpoint`]) and put back
//! into an SMS built from the same config ([`SensoryMotorSystem::restore`]), it makes the
//! trial run as it did: everything else of the SMS is reset or reseeded at each trial.

use crate::sms::{SensoryMotorSystem, SmsStats};
use crate::switch::SwitchesState;
use crate::{EntryHistory, ErrorMemory, QTable};
use lida_core::config::LearningRateConfig;
use serde::{Deserialize, Serialize};

/// The SMS's state at the start of a trial.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SmsState {
    /// Per FSM, in priority order.
    pub fsms: Vec<FsmState>,
    /// The run's counters so far.
    pub stats: SmsStats,
    /// The switches applied and still pending.
    pub switches: SwitchesState,
}

/// One FSM's memories.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FsmState {
    /// The FSM (checked on restore).
    pub name: String,
    /// Its rewards database.
    pub q: QTable,
    /// Its errors database.
    pub errors: ErrorMemory,
    /// Each entry's errors and visits.
    pub entries: crate::policy::Entries<EntryHistory>,
    /// Its learning-rate policy's state (none unless the SMS learns).
    pub policy: Option<PolicyState>,
}

/// A learning-rate policy in force and its state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PolicyState {
    /// Its name (checked on restore).
    pub name: String,
    /// The config it was switched to (none: the agent config's own).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub switched_to: Option<LearningRateConfig>,
    /// Its [`crate::LearningRatePolicy::snapshot`].
    pub state: serde_json::Value,
}

/// Why a state does not fit an SMS.
#[derive(Debug, thiserror::Error)]
pub enum RestoreError {
    /// The state is of another agent (FSMs or policies differ).
    #[error("the SMS state does not fit this agent: {0}")]
    Mismatch(String),
    /// A policy's state did not deserialize.
    #[error("the SMS state of FSM `{fsm}`'s policy: {source}")]
    Policy {
        /// The FSM.
        fsm: String,
        /// serde's words.
        source: serde_json::Error,
    },
}

impl SensoryMotorSystem {
    /// The state that lasts across trials (take it at a trial's start, before its first
    /// cycle). Fails only if a policy's state does not serialize.
    pub fn checkpoint(&self) -> Result<SmsState, serde_json::Error> {
        let switched = self.switches().in_force();
        let fsms = self
            .fsms()
            .iter()
            .map(|f| {
                let policy = f
                    .policy
                    .as_ref()
                    .map(|p| {
                        Ok::<_, serde_json::Error>(PolicyState {
                            name: p.name().to_owned(),
                            switched_to: switched.get(&f.name).cloned(),
                            state: p.snapshot()?,
                        })
                    })
                    .transpose()?;
                Ok(FsmState {
                    name: f.name.clone(),
                    q: f.q.clone(),
                    errors: f.errors,
                    entries: f.entries.clone(),
                    policy,
                })
            })
            .collect::<Result<_, serde_json::Error>>()?;
        Ok(SmsState {
            fsms,
            stats: self.stats(),
            switches: self.switches().state(),
        })
    }

    /// Puts `state` (a [`Self::checkpoint`] of an SMS built from the same config) back.
    pub fn restore(&mut self, state: &SmsState) -> Result<(), RestoreError> {
        if state.fsms.len() != self.fsms().len() {
            return Err(RestoreError::Mismatch(format!(
                "{} FSMs saved, {} in the network",
                state.fsms.len(),
                self.fsms().len()
            )));
        }
        self.switches_mut()
            .restore(&state.switches)
            .map_err(RestoreError::Mismatch)?;
        let registry = self.switches().registry().clone();
        for (fsm, saved) in self.fsms_mut().iter_mut().zip(&state.fsms) {
            if fsm.name != saved.name {
                return Err(RestoreError::Mismatch(format!(
                    "FSM `{}` saved where `{}` is",
                    saved.name, fsm.name
                )));
            }
            fsm.q = saved.q.clone();
            fsm.errors = saved.errors;
            fsm.entries = saved.entries.clone();
            restore_policy(fsm, saved.policy.as_ref(), &registry)?;
        }
        for saved in &state.fsms {
            if let Some(config) = saved.policy.as_ref().and_then(|p| p.switched_to.clone()) {
                self.switches_mut().restore_in_force(&saved.name, config);
            }
        }
        self.set_stats(state.stats);
        Ok(())
    }
}

/// Puts the FSM's saved policy back: the one it was switched to, if any, with its state.
fn restore_policy(
    fsm: &mut crate::fsm::Fsm,
    saved: Option<&PolicyState>,
    registry: &crate::PolicyRegistry,
) -> Result<(), RestoreError> {
    let Some(saved) = saved else {
        return match fsm.policy {
            None => Ok(()),
            Some(_) => Err(RestoreError::Mismatch(format!(
                "FSM `{}` has a policy but none was saved",
                fsm.name
            ))),
        };
    };
    if let Some(config) = &saved.switched_to {
        let policy = registry.build(config).map_err(|e| {
            RestoreError::Mismatch(format!("FSM `{}`'s switched policy: {e}", fsm.name))
        })?;
        fsm.set_policy(policy);
    }
    let Some(policy) = fsm.policy.as_mut() else {
        return Err(RestoreError::Mismatch(format!(
            "FSM `{}` has no policy but one was saved",
            fsm.name
        )));
    };
    if policy.name() != saved.name {
        return Err(RestoreError::Mismatch(format!(
            "FSM `{}`: policy `{}` saved, `{}` in force",
            fsm.name,
            saved.name,
            policy.name()
        )));
    }
    policy
        .restore(saved.state.clone())
        .map_err(|source| RestoreError::Policy {
            fsm: fsm.name.clone(),
            source,
        })
}
