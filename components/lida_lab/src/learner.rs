//! One learner's learning rates: a policy instance from the SMS's registry, asked through the
//! SMS's own interface ([`UpdateContext`]), with the error memories the SMS keeps beside it
//! (the FSM's and each entry's n, s, and the entry's visits), and the SMS's check of β.

use lida_core::InvalidConfig;
use lida_sms::{ErrorMemory, LearningRatePolicy, UpdateContext};

/// Builds a fresh instance of the policy under test (one per learner, per weight).
pub type MakePolicy<'a> =
    &'a (dyn Fn() -> Result<Box<dyn LearningRatePolicy>, InvalidConfig> + Sync);

/// What one update tells the policy.
#[derive(Clone, Copy, Debug)]
pub struct Update {
    /// The entry (an arm; 0 where there is one).
    pub entry: usize,
    /// The target (observed value) the error is taken against.
    pub reward: f64,
    /// The estimate before the update.
    pub q_before: f64,
    /// The error δ = target − estimate.
    pub delta: f64,
    /// The weight's input.
    pub x: f64,
    /// ‖x‖² of the example.
    pub x_norm_sq: f64,
    /// The update's number within the run (the context's `step`).
    pub step: u32,
}

/// A policy instance with the memories the SMS keeps for it.
#[derive(Debug)]
pub struct Learner {
    fsm: String,
    commands: Vec<String>,
    policy: Box<dyn LearningRatePolicy>,
    memory: ErrorMemory,
    entries: Vec<(ErrorMemory, u64)>,
}

impl Learner {
    /// A learner called `fsm` (the context's `fsm`, a remote policy's key) over `entries`
    /// entries, asking `policy`.
    pub fn new(fsm: &str, entries: usize, policy: Box<dyn LearningRatePolicy>) -> Self {
        Self {
            fsm: fsm.to_owned(),
            commands: (0..entries).map(|k| format!("e{k}")).collect(),
            policy,
            memory: ErrorMemory::default(),
            entries: vec![(ErrorMemory::default(), 0); entries],
        }
    }

    /// Whether the policy couples the weights of an example (see
    /// [`LearningRatePolicy::couples_weights`]): then ask [`Self::rate_example`].
    pub fn couples_weights(&self) -> bool {
        self.policy.couples_weights()
    }

    /// β for each weight of one example (`updates[i].entry` the weight, δ the same for all),
    /// asked of the policy at once and checked as [`Self::rate`] checks one; then δ goes into
    /// the FSM's memory once (one error of the example) and into each weight's memory.
    pub fn rate_example(&mut self, updates: &[Update]) -> Result<Vec<f64>, String> {
        let ctxs: Vec<UpdateContext<'_>> = updates
            .iter()
            .map(|u| context(&self.fsm, &self.commands, self.memory, &self.entries, u))
            .collect();
        let name = self.policy.name().to_owned();
        let step = updates.first().map_or(0, |u| u.step);
        let rates = self.policy.rate_example(&ctxs).map_err(|e| {
            format!(
                "learning-rate policy `{name}` failed for `{}` at update {step}: {e}",
                self.fsm
            )
        })?;
        let betas: Vec<f64> = rates.iter().map(|r| r.beta).collect();
        if let Some(bad) = betas.iter().find(|b| !(0.0..=1.0).contains(*b)) {
            return Err(format!(
                "learning-rate policy `{name}` gave β = {bad} for `{}` at update {step} (β must \
                 be a finite number in [0, 1])",
                self.fsm
            ));
        }
        if let Some(u) = updates.first() {
            self.memory.record(u.delta);
        }
        for u in updates {
            let entry = &mut self.entries[u.entry];
            entry.0.record(u.delta);
            entry.1 += 1;
        }
        Ok(betas)
    }

    /// β for `u`, checked as the SMS checks it (a finite number in [0, 1]); then δ goes into
    /// the memories. An error says which policy failed where, and why.
    pub fn rate(&mut self, u: &Update) -> Result<f64, String> {
        let ctx = context(&self.fsm, &self.commands, self.memory, &self.entries, u);
        let name = self.policy.name().to_owned();
        let rate = self.policy.rate(&ctx).map_err(|e| {
            format!(
                "learning-rate policy `{name}` failed for `{}` at update {}: {e}",
                self.fsm, u.step
            )
        })?;
        if !(0.0..=1.0).contains(&rate.beta) {
            return Err(format!(
                "learning-rate policy `{name}` gave β = {} for `{}` at update {} (β must be a \
                 finite number in [0, 1])",
                rate.beta, self.fsm, u.step
            ));
        }
        self.memory.record(u.delta);
        let entry = &mut self.entries[u.entry];
        entry.0.record(u.delta);
        entry.1 += 1;
        Ok(rate.beta)
    }
}

/// The context of `u` for the learner whose fields are given (disjoint from its policy).
fn context<'a>(
    fsm: &'a str,
    commands: &'a [String],
    memory: ErrorMemory,
    entries: &[(ErrorMemory, u64)],
    u: &Update,
) -> UpdateContext<'a> {
    let (entry_memory, visits) = entries[u.entry];
    UpdateContext {
        fsm,
        state: 0,
        command: &commands[u.entry],
        entry: u.entry as u64,
        reward: u.reward,
        q_before: u.q_before,
        max_next_q: 0.0,
        gamma: 0.0,
        delta: u.delta,
        fsm_memory: memory,
        entry_memory,
        visits,
        trial: 0,
        step: u.step,
        x: u.x,
        x_norm_sq: u.x_norm_sq,
    }
}

/// A standard normal draw by Box–Muller from two uniforms of `rng` (as the SMS's reward noise
/// draws it: the second normal of the pair is not kept).
pub fn normal(rng: &mut impl rand::Rng) -> f64 {
    let u1 = 1.0 - rng.random::<f64>();
    let u2 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;
    use lida_core::config::LearningRateConfig;
    use lida_sms::PolicyRegistry;

    fn update(entry: usize, delta: f64) -> Update {
        Update {
            entry,
            reward: delta,
            q_before: 0.0,
            delta,
            x: 1.0,
            x_norm_sq: 1.0,
            step: 0,
        }
    }

    #[test]
    fn visits_count_per_entry_and_a_bad_beta_is_an_error() {
        let mut c = LearningRateConfig::named("visit_count");
        c.params.insert("omega".into(), 1.0);
        let policy = PolicyRegistry::with_builtins().build(&c).unwrap();
        let mut l = Learner::new("bandit", 2, policy);
        let betas: Vec<f64> = [(0, 1.0), (0, 1.0), (1, 1.0), (0, 1.0)]
            .iter()
            .map(|&(e, d)| l.rate(&update(e, d)).unwrap())
            .collect();
        assert_eq!(betas, [1.0, 0.5, 1.0, 1.0 / 3.0]);
        let mut script = LearningRateConfig::named("script");
        script.script = Some("two.rhai".into());
        script.script_source = Some("fn beta(ctx) { ctx.x * 2.0 }".into());
        let registry = PolicyRegistry::with_builtins();
        let mut l = Learner::new("w0", 1, registry.build(&script).unwrap());
        let e = l.rate(&update(0, 1.0)).unwrap_err();
        assert!(e.contains("β = 2") && e.contains("`w0`"), "{e}");
    }
}
