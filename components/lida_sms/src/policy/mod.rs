//! Learning-rate policies: how β of eq. (1) is set. An open set: a trait, and a registry keyed
//! by the policy's TOML name, so a new policy plugs in without touching the SMS.
//!
//! A policy is stateful: it sees one update's context ([`UpdateContext`]: the error δ, the
//! FSM's and the entry's error memory, the entry's visits, the stamp), returns β with the
//! memory it computed β from ([`Rate`]), and keeps whatever it needs across updates and trials.
//! Its state serializes to JSON ([`LearningRatePolicy::snapshot`]), for checkpoints.
//!
//! Built in (see [`PolicyInfo`] of each, listed by `lida policies`): `constant`, `dynamic` (the
//! paper's), `visit_count`, `kalman`, `pearce_hall`, `delta_bar_delta`, `idbd`, `herzfeld`,
//! `autostep` (Mahmood et al.'s), `autostep_per_weight` (our earlier variant), `alpha_bound`, and `consistency` (this project's, from the box task's errors).
//! Open: `script` (a Rhai script's `fn beta(ctx)`) and `remote` (another process's reply).

mod alpha_bound;
mod autostep;
mod consistency;
mod constant;
mod delta_bar_delta;
mod dynamic;
mod entries;
mod herzfeld;
mod idbd;
mod kalman;
mod params;
mod pearce_hall;
mod remote;
mod script;
mod script_context;
mod script_error;
mod visit_count;

pub use alpha_bound::AlphaBound;
pub use autostep::Autostep;
pub use consistency::Consistency;
pub use constant::Constant;
pub use delta_bar_delta::DeltaBarDelta;
pub use dynamic::{Dynamic, ScopedMemory};
pub use entries::Entries;
pub use herzfeld::Herzfeld;
pub use idbd::Idbd;
pub use kalman::Kalman;
pub use params::{ParamSpec, Params, PolicyInfo, Range};
pub use pearce_hall::PearceHall;
pub use remote::{PolicyServer, Remote, RemoteQuery, RemoteReply};
pub use script::{DEFAULT_MAX_OPERATIONS, Script, ScriptSyntaxError, compile as compile_script};
pub use visit_count::VisitCount;

use crate::ErrorMemory;
use lida_core::InvalidConfig;
use lida_core::config::LearningRateConfig;
use std::collections::BTreeMap;
use std::fmt::{self, Debug};
use std::sync::Arc;

/// Identifies a Q entry (state, command) within its FSM: `state × commands + command`.
pub type EntryKey = u64;

/// What a policy sees of one update, before Q changes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UpdateContext<'a> {
    /// The learning FSM.
    pub fsm: &'a str,
    /// Its state when the command was chosen.
    pub state: u64,
    /// The command's name.
    pub command: &'a str,
    /// The entry (state, command) within the FSM, for per-entry state.
    pub entry: EntryKey,
    /// Immediate reward r.
    pub reward: f64,
    /// Q(x, m) before the update.
    pub q_before: f64,
    /// E(y), the largest Q of the next state.
    pub max_next_q: f64,
    /// Discount γ.
    pub gamma: f64,
    /// The error δ = r + γ·E(y) − Q(x, m).
    pub delta: f64,
    /// The FSM's errors database (the paper's n, s), before this error.
    pub fsm_memory: ErrorMemory,
    /// The entry's errors (n, s), before this error.
    pub entry_memory: ErrorMemory,
    /// Earlier updates of this entry.
    pub visits: u64,
    /// Trial of the update.
    pub trial: u32,
    /// Step of the rewarded command.
    pub step: u32,
    /// The input of the weight being updated: the update is w ← w + β·δ·x. 1 in the tabular
    /// SMS (one-hot features: Q(x, m) is the weight of the one active feature), where every
    /// rule reduces to its tabular form; a linear learner (`lida lab`'s tracking task) passes
    /// each weight's own input.
    pub x: f64,
    /// ‖x‖², the squared norm of the whole input vector the weight's input belongs to (1 in
    /// the tabular SMS), for rules that bound a step by it (the α-bound).
    pub x_norm_sq: f64,
}

/// A policy's answer: β for this update, and the memory (n, s) β was computed from (what the
/// trace records).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rate {
    /// The learning rate applied: Q ← Q + β·δ. Must be finite and in [0, 1].
    pub beta: f64,
    /// Errors in the memory used.
    pub n: f64,
    /// Sign switches in the memory used.
    pub s: f64,
}

impl Rate {
    /// β, recorded with the FSM's errors database (for policies that keep no error memory).
    pub fn with_fsm_memory(beta: f64, ctx: &UpdateContext<'_>) -> Self {
        Self {
            beta,
            n: ctx.fsm_memory.n as f64,
            s: ctx.fsm_memory.s as f64,
        }
    }
}

/// A learning-rate policy: stateful, one instance per FSM, its state serializable.
pub trait LearningRatePolicy: Debug + Send {
    /// The name it is registered under (recorded in the trace).
    fn name(&self) -> &str;

    /// β for the update `ctx` describes. Called once per update, before Q changes; the
    /// policy advances its own state here (δ is already known).
    fn rate(&mut self, ctx: &UpdateContext<'_>) -> Result<Rate, PolicyFailure>;

    /// Whether β of one weight depends on the other weights of the same example (Autostep's
    /// normaliser sums over them): then a linear learner asks one instance for the whole
    /// example with [`Self::rate_example`] rather than one instance per weight. `false` by
    /// default; the tabular SMS, one feature active per update, never needs it.
    fn couples_weights(&self) -> bool {
        false
    }

    /// β for every weight of one example (one context per weight, its `entry` the weight), in
    /// order, before any weight moves. By default each context is [`Self::rate`]d in turn.
    fn rate_example(&mut self, ctxs: &[UpdateContext<'_>]) -> Result<Vec<Rate>, PolicyFailure> {
        ctxs.iter().map(|c| self.rate(c)).collect()
    }

    /// The policy's state (memories, traces), as JSON.
    fn snapshot(&self) -> Result<serde_json::Value, serde_json::Error>;

    /// Replaces the policy's state with a [`LearningRatePolicy::snapshot`] of the same policy.
    fn restore(&mut self, state: serde_json::Value) -> Result<(), serde_json::Error>;
}

/// Snapshot and restore for a policy whose whole state is `Self` (all built-ins).
macro_rules! serde_state {
    () => {
        fn snapshot(&self) -> Result<serde_json::Value, serde_json::Error> {
            serde_json::to_value(self)
        }

        fn restore(&mut self, state: serde_json::Value) -> Result<(), serde_json::Error> {
            *self = serde_json::from_value(state)?;
            Ok(())
        }
    };
}
pub(crate) use serde_state;

/// Why a policy gave no β for an update: a script's runtime error, a server that did not
/// answer. The SMS adds the policy, FSM and stamp ([`PolicyError`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PolicyFailure(pub String);

impl PolicyFailure {
    /// A failure saying `message`.
    pub fn new(message: impl Into<String>) -> Self {
        Self(message.into())
    }
}

impl fmt::Display for PolicyFailure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// What went wrong with a policy's β.
#[derive(Clone, Debug, PartialEq)]
pub enum PolicyProblem {
    /// It gave a β that is not a finite number in [0, 1].
    OutOfRange(f64),
    /// It gave none.
    Failed(PolicyFailure),
}

/// A policy that gave no usable β: the run stops, naming the policy, the FSM and the stamp.
#[derive(Clone, Debug, PartialEq)]
pub struct PolicyError {
    /// The policy (its name in the trace).
    pub policy: String,
    /// The FSM it was asked for.
    pub fsm: String,
    /// Trial of the update.
    pub trial: u32,
    /// Step of the update.
    pub step: u32,
    /// What went wrong.
    pub problem: PolicyProblem,
}

impl fmt::Display for PolicyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (policy, fsm, trial, step) = (&self.policy, &self.fsm, self.trial, self.step);
        match &self.problem {
            PolicyProblem::OutOfRange(beta) => write!(
                f,
                "learning-rate policy `{policy}` gave β = {beta} for FSM `{fsm}` at trial \
                 {trial} step {step} (β must be a finite number in [0, 1])"
            ),
            PolicyProblem::Failed(why) => write!(
                f,
                "learning-rate policy `{policy}` failed for FSM `{fsm}` at trial {trial} step \
                 {step}: {why}"
            ),
        }
    }
}

impl std::error::Error for PolicyError {}

/// Builds a policy from its config (name, scope, params); errors name the field (path relative
/// to the `learning_rate` table: `policy`, `scope`, `params.beta`, ...).
pub type PolicyFactory = Arc<
    dyn Fn(&LearningRateConfig) -> Result<Box<dyn LearningRatePolicy>, InvalidConfig> + Send + Sync,
>;

struct Registered {
    factory: PolicyFactory,
    info: Option<&'static PolicyInfo>,
}

/// The policies an agent config may name.
#[derive(Clone)]
pub struct PolicyRegistry {
    policies: BTreeMap<String, Arc<Registered>>,
}

impl Debug for PolicyRegistry {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("PolicyRegistry")
            .field("names", &self.policies.keys().collect::<Vec<_>>())
            .finish()
    }
}

impl Default for PolicyRegistry {
    fn default() -> Self {
        Self::with_builtins()
    }
}

/// The built-in policies: their descriptions and factories.
pub const BUILTINS: &[(&PolicyInfo, BuiltinFactory)] = &[
    (&constant::INFO, Constant::build),
    (&dynamic::INFO, Dynamic::build),
    (&visit_count::INFO, VisitCount::build),
    (&kalman::INFO, Kalman::build),
    (&pearce_hall::INFO, PearceHall::build),
    (&delta_bar_delta::INFO, DeltaBarDelta::build),
    (&idbd::INFO, Idbd::build),
    (&herzfeld::INFO, Herzfeld::build),
    (&autostep::INFO, Autostep::build),
    (&autostep::INFO_PER_WEIGHT, Autostep::build_per_weight),
    (&alpha_bound::INFO, AlphaBound::build),
    (&consistency::INFO, Consistency::build),
];

/// The policies whose rule is not ours: a script's, a server's. Registered with the built-ins,
/// listed by `lida policies` after them.
pub const OPEN: &[(&PolicyInfo, BuiltinFactory)] = &[
    (&script::INFO, Script::build),
    (&remote::INFO, |config| Remote::build(config, None)),
];

/// The factory of a built-in policy.
pub type BuiltinFactory =
    fn(&LearningRateConfig) -> Result<Box<dyn LearningRatePolicy>, InvalidConfig>;

impl PolicyRegistry {
    /// An empty registry.
    pub fn empty() -> Self {
        Self {
            policies: BTreeMap::new(),
        }
    }

    /// The registry with every built-in policy ([`BUILTINS`]) and the open ones ([`OPEN`]):
    /// `script`, and `remote` with no server connected (see [`Self::connect_remote`]).
    pub fn with_builtins() -> Self {
        let mut registry = Self::empty();
        for (info, factory) in BUILTINS.iter().chain(OPEN) {
            registry.insert(info.name, Arc::new(*factory), Some(info));
        }
        registry
    }

    /// Makes `remote` ask `server`.
    pub fn connect_remote(&mut self, server: Arc<dyn PolicyServer>) {
        let factory =
            move |config: &LearningRateConfig| Remote::build(config, Some(server.clone()));
        self.insert(remote::INFO.name, Arc::new(factory), Some(&remote::INFO));
    }

    /// Adds (or replaces) the policy called `name`.
    pub fn register<F>(&mut self, name: &str, factory: F)
    where
        F: Fn(&LearningRateConfig) -> Result<Box<dyn LearningRatePolicy>, InvalidConfig>
            + Send
            + Sync
            + 'static,
    {
        self.insert(name, Arc::new(factory), None);
    }

    fn insert(&mut self, name: &str, factory: PolicyFactory, info: Option<&'static PolicyInfo>) {
        let registered = Registered { factory, info };
        self.policies.insert(name.to_owned(), Arc::new(registered));
    }

    /// Registered names, sorted.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.policies.keys().map(String::as_str)
    }

    /// The description of `name`, if it is a documented (built-in) policy.
    pub fn info(&self, name: &str) -> Option<&'static PolicyInfo> {
        self.policies.get(name).and_then(|r| r.info)
    }

    /// Builds the policy `config.policy` with its scope and params. Errors carry paths
    /// relative to the `learning_rate` table (`policy`, `scope`, `params.beta`, ...).
    pub fn build(
        &self,
        config: &LearningRateConfig,
    ) -> Result<Box<dyn LearningRatePolicy>, InvalidConfig> {
        let registered = self.policies.get(&config.policy).ok_or_else(|| {
            InvalidConfig::unknown(
                "policy",
                "learning-rate policy",
                &config.policy,
                self.names(),
            )
        })?;
        (registered.factory)(config)
    }
}

#[cfg(test)]
pub(crate) mod testing {
    //! Helpers for the policies' unit tests.
    use super::*;
    use lida_core::config::Scope;

    /// A config for `policy` with `params`.
    pub fn config(policy: &str, scope: Option<Scope>, kv: &[(&str, f64)]) -> LearningRateConfig {
        LearningRateConfig {
            scope,
            params: kv.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
            ..LearningRateConfig::named(policy)
        }
    }

    /// Builds a built-in.
    pub fn build(
        policy: &str,
        scope: Option<Scope>,
        kv: &[(&str, f64)],
    ) -> Box<dyn LearningRatePolicy> {
        PolicyRegistry::with_builtins()
            .build(&config(policy, scope, kv))
            .unwrap()
    }

    /// The context of an update of `entry` with error `delta` and `visits` earlier visits.
    pub fn ctx(entry: EntryKey, delta: f64, visits: u64) -> UpdateContext<'static> {
        UpdateContext {
            fsm: "f",
            state: entry,
            command: "c",
            entry,
            reward: delta,
            q_before: 0.0,
            max_next_q: 0.0,
            gamma: 0.9,
            delta,
            fsm_memory: ErrorMemory::default(),
            entry_memory: ErrorMemory::default(),
            visits,
            trial: 0,
            step: 0,
            x: 1.0,
            x_norm_sq: 1.0,
        }
    }

    /// β of a sequence of (entry, δ) updates, visits counted per entry.
    pub fn betas(policy: &mut dyn LearningRatePolicy, updates: &[(EntryKey, f64)]) -> Vec<f64> {
        let mut visits = BTreeMap::new();
        updates
            .iter()
            .map(|&(entry, delta)| {
                let k = visits.entry(entry).or_insert(0);
                let rate = policy.rate(&ctx(entry, delta, *k)).unwrap();
                *k += 1;
                rate.beta
            })
            .collect()
    }

    /// Asserts two sequences agree to 1e-15.
    pub fn assert_close(got: &[f64], want: &[f64]) {
        assert_eq!(got.len(), want.len(), "{got:?} vs {want:?}");
        for (i, (g, w)) in got.iter().zip(want).enumerate() {
            assert!(
                (g - w).abs() < 1e-15,
                "update {i}: got {g}, want {w} ({got:?})"
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::testing::*;
    use super::*;
    use lida_core::config::Scope;

    #[test]
    fn bad_names_and_params_are_errors_naming_them() {
        let r = PolicyRegistry::with_builtins();
        let e = r.build(&config("dynamc", None, &[])).unwrap_err();
        assert_eq!(e.path, "policy");
        assert!(e.candidates.contains(&"dynamic".to_string()));
        let path = |c| r.build(&c).unwrap_err().path;
        assert_eq!(path(config("constant", None, &[])), "params.beta");
        assert_eq!(
            path(config("constant", None, &[("beta", 1.5)])),
            "params.beta"
        );
        assert_eq!(
            path(config("dynamic", None, &[("tetha", 1.0)])),
            "params.tetha"
        );
        assert_eq!(
            path(config("dynamic", None, &[("decay", 0.0)])),
            "params.decay"
        );
        assert_eq!(path(config("kalman", Some(Scope::Entry), &[])), "scope");
        assert_eq!(
            path(config("herzfeld", None, &[("bins", 2.5)])),
            "params.bins"
        );
        assert!(
            r.build(&config("herzfeld", Some(Scope::Entry), &[]))
                .is_ok()
        );
    }

    #[test]
    fn every_builtin_builds_with_its_defaults_and_reports_its_name() {
        let r = PolicyRegistry::with_builtins();
        for (info, _) in BUILTINS {
            let mut c = config(info.name, None, &[]);
            for p in info.params.iter().filter(|p| p.default.is_none()) {
                c.params.insert(p.name.to_owned(), 0.5);
            }
            let p = r.build(&c).unwrap();
            assert_eq!(p.name(), info.name);
            assert_eq!(r.info(info.name).unwrap().name, info.name);
        }
        assert_eq!(r.names().count(), BUILTINS.len() + OPEN.len());
    }

    #[test]
    fn a_snapshot_restores_the_state() {
        let mut a = build("kalman", None, &[]);
        betas(a.as_mut(), &[(0, 1.0), (1, 2.0), (0, -1.0)]);
        let saved = a.snapshot().unwrap();
        let mut b = build("kalman", None, &[]);
        b.restore(saved).unwrap();
        assert_eq!(
            betas(a.as_mut(), &[(0, 1.0), (2, 1.0)]),
            betas(b.as_mut(), &[(0, 1.0), (2, 1.0)])
        );
        assert!(b.restore(serde_json::json!({"nonsense": 1})).is_err());
    }

    #[test]
    fn registry_is_open() {
        #[derive(Debug)]
        struct Half;
        impl LearningRatePolicy for Half {
            fn name(&self) -> &str {
                "half"
            }
            fn rate(&mut self, ctx: &UpdateContext<'_>) -> Result<Rate, PolicyFailure> {
                Ok(Rate::with_fsm_memory(0.5 / (1.0 + ctx.visits as f64), ctx))
            }
            fn snapshot(&self) -> Result<serde_json::Value, serde_json::Error> {
                Ok(serde_json::Value::Null)
            }
            fn restore(&mut self, _: serde_json::Value) -> Result<(), serde_json::Error> {
                Ok(())
            }
        }
        let mut r = PolicyRegistry::with_builtins();
        r.register("half", |_| Ok(Box::new(Half)));
        let mut p = r.build(&config("half", None, &[])).unwrap();
        assert_eq!(p.rate(&ctx(0, 1.0, 1)).unwrap().beta, 0.25);
        assert!(r.info("half").is_none());
    }
}
