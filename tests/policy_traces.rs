//! Every built-in learning-rate policy, run for 10 trials × 500 steps in process: each traced β
//! must equal its published formula recomputed here from the trace alone (fsm, state, command,
//! δ, the order of updates) — an independent re-implementation, not a call into the policies.
//! Memories persist across trials (the checker never resets), visits count per entry, and a β
//! outside [0, 1] stops the run with an error instead of a panic.

mod common;

use lida_core::config::{AgentConfig, LearningRateConfig, Scope};
use lida_core::{RewardEvent, RewardUpdate, Stamp};
use lida_environment::World;
use lida_runtime::run::run_with;
use lida_runtime::{BuildContext, Executor, Observer, Protocol, RunError, run_in_process};
use lida_sms::policy::{PolicyFailure, PolicyProblem};
use lida_sms::{LearningRatePolicy, PolicyRegistry, Rate, UpdateContext};
use std::collections::HashMap;

#[derive(Default)]
struct Collect(Vec<RewardUpdate>);

impl Observer for Collect {
    fn on_reward(&mut self, _: &Stamp, event: &RewardEvent) {
        self.0.extend(event.update.clone());
    }
}

fn protocol() -> Protocol {
    Protocol {
        seed: 21,
        trials: 10,
        steps: 500,
        ..Protocol::default()
    }
}

/// `agent_configs/dynamic.toml` with its policy swapped.
fn agent(policy: &str, scope: Option<Scope>, params: &[(&str, f64)]) -> AgentConfig {
    let mut agent = common::condition("dynamic");
    agent.sms.learning_rate = Some(LearningRateConfig {
        scope,
        params: params.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
        ..LearningRateConfig::named(policy)
    });
    agent
}

fn trace(policy: &str, scope: Option<Scope>, params: &[(&str, f64)]) -> Vec<RewardUpdate> {
    let mut collect = Collect::default();
    let agent = agent(policy, scope, params);
    run_in_process(&agent, &common::paper_world(), &protocol(), &mut collect).unwrap();
    collect.0
}

type Entry = (String, u64, String);

fn entry(u: &RewardUpdate) -> Entry {
    (u.fsm.clone(), u.state, u.command.clone())
}

/// The key of a scoped memory: the FSM, or the entry.
fn scope_key(u: &RewardUpdate, per_entry: bool) -> Entry {
    if per_entry {
        entry(u)
    } else {
        (u.fsm.clone(), 0, String::new())
    }
}

/// The formulas of the issue, one state machine each, fed the trace in order.
enum Model {
    Constant(f64),
    Dynamic {
        theta: f64,
        decay: f64,
        tolerance: f64,
        per_entry: bool,
        memory: HashMap<Entry, (f64, f64, Option<bool>)>,
    },
    VisitCount(f64, f64),
    Kalman(f64, f64, f64, HashMap<Entry, f64>),
    PearceHall([f64; 4], HashMap<Entry, f64>),
    DeltaBarDelta([f64; 4], HashMap<Entry, (f64, f64)>),
    Idbd(f64, f64, HashMap<Entry, (f64, f64)>),
    /// α0, μ, τ; per entry (α, h, v).
    Autostep([f64; 3], HashMap<Entry, (f64, f64, f64)>),
    Herzfeld {
        beta0: f64,
        sigma: f64,
        bins: usize,
        range: f64,
        per_entry: bool,
        memory: HashMap<Entry, (Vec<f64>, Option<f64>)>,
    },
}

impl Model {
    /// β of update `u` given `k` earlier updates of its entry, and (for dynamic) the (n, s)
    /// it came from.
    fn beta(&mut self, u: &RewardUpdate, k: u64) -> (f64, Option<(f64, f64)>) {
        let d = u.delta;
        match self {
            Model::Constant(b) => (*b, None),
            Model::Dynamic {
                theta,
                decay,
                tolerance,
                per_entry,
                memory,
            } => {
                let (n, s, last) = memory.entry(scope_key(u, *per_entry)).or_default();
                let beta = 1.0 / (1.0 + (-(*n - 2.0 * *s) * *theta).exp());
                let before = (*n, *s);
                if d.abs() > *tolerance {
                    let switched = last.is_some_and(|l| l != (d > 0.0));
                    *n = *decay * *n + 1.0;
                    *s = *decay * *s + f64::from(u8::from(switched));
                    *last = Some(d > 0.0);
                }
                (beta, Some(before))
            }
            Model::VisitCount(beta0, omega) => (*beta0 * ((k + 1) as f64).powf(-*omega), None),
            Model::Kalman(q, r, p0, p) => {
                let p = p.entry(entry(u)).or_insert(*p0);
                let predicted = *p + *q;
                let beta = predicted / (predicted + *r);
                *p = (1.0 - beta) * predicted;
                (beta, None)
            }
            Model::PearceHall([alpha0, eta, kappa, scale], alpha) => {
                let a = alpha.entry(entry(u)).or_insert(*alpha0);
                let beta = f64::min(1.0, *kappa * *a);
                *a = *eta * f64::min(1.0, d.abs() / *scale) + (1.0 - *eta) * *a;
                (beta, None)
            }
            Model::DeltaBarDelta([beta0, kappa, phi, theta], state) => {
                let (b, bar) = state.entry(entry(u)).or_insert((*beta0, 0.0));
                let beta = *b;
                if d * *bar > 0.0 {
                    *b = f64::min(1.0, *b + *kappa);
                } else if d * *bar < 0.0 {
                    *b *= 1.0 - *phi;
                }
                *bar = (1.0 - *theta) * d + *theta * *bar;
                (beta, None)
            }
            Model::Idbd(beta0, mu, state) => {
                let (l, h) = state.entry(entry(u)).or_insert((beta0.ln(), 0.0));
                *l = f64::min(0.0, *l + *mu * d * *h);
                let beta = l.exp();
                *h = *h * f64::max(0.0, 1.0 - beta) + beta * d;
                (beta, None)
            }
            Model::Autostep([alpha0, mu, tau], state) => {
                // Mahmood et al. (2012), Table 1, with one-hot features (x = 1).
                let (a, h, v) = state.entry(entry(u)).or_insert((*alpha0, 0.0, 0.0));
                let g = d * *h;
                *v = f64::max(g.abs(), *v + *a * (g.abs() - *v) / *tau);
                if *v > 0.0 {
                    *a *= (*mu * g / *v).exp();
                }
                *a /= f64::max(*a, 1.0);
                *h = *h * (1.0 - *a) + *a * d;
                (*a, None)
            }
            Model::Herzfeld {
                beta0,
                sigma,
                bins,
                range,
                per_entry,
                memory,
            } => {
                let (w, previous) = memory
                    .entry(scope_key(u, *per_entry))
                    .or_insert_with(|| (vec![*beta0; *bins], None));
                let bin = |x: f64| {
                    let x = (x.clamp(-*range, *range) + *range) / (2.0 * *range) * *bins as f64;
                    usize::min(*bins - 1, x.floor() as usize)
                };
                let beta = w[bin(d)];
                if d != 0.0 {
                    if let Some(p) = *previous {
                        let sign = if (p > 0.0) == (d > 0.0) { 1.0 } else { -1.0 };
                        w[bin(p)] = (w[bin(p)] + *sigma * sign).clamp(0.0, 1.0);
                    }
                    *previous = Some(d);
                }
                (beta, None)
            }
        }
    }
}

/// Checks a trace against `model`; returns how many distinct β values it saw.
fn check(name: &str, updates: &[RewardUpdate], mut model: Model) -> usize {
    assert!(updates.len() > 3000, "{name}: {} updates", updates.len());
    assert_eq!(updates.last().unwrap().trial, 9, "{name}: ten trials");
    let mut visits: HashMap<Entry, u64> = HashMap::new();
    let mut fsm_memory: HashMap<String, (f64, f64, Option<bool>)> = HashMap::new();
    let mut distinct: Vec<f64> = Vec::new();
    for (i, u) in updates.iter().enumerate() {
        let k = visits.entry(entry(u)).or_default();
        assert_eq!(u.visits, *k, "{name} update {i}: visits {u:?}");
        let (beta, memory) = model.beta(u, *k);
        *k += 1;
        assert!(
            (u.beta - beta).abs() <= 1e-12,
            "{name} update {i}: traced β {} but the formula gives {beta}: {u:?}",
            u.beta
        );
        assert_eq!(u.q_after, u.q_before + u.beta * u.delta, "{name} {i}");
        assert_eq!(u.policy, name.split(' ').next().unwrap());
        // n, s: the memory β came from (dynamic), else the FSM's errors database.
        let (n, s, last) = fsm_memory.entry(u.fsm.clone()).or_default();
        let (want_n, want_s) = memory.unwrap_or((*n, *s));
        assert_eq!((u.n, u.s), (want_n, want_s), "{name} update {i}: {u:?}");
        if u.delta != 0.0 {
            *s += f64::from(u8::from(last.is_some_and(|l| l != (u.delta > 0.0))));
            *n += 1.0;
            *last = Some(u.delta > 0.0);
        }
        if !distinct.contains(&u.beta) && distinct.len() < 100 {
            distinct.push(u.beta);
        }
    }
    distinct.len()
}

fn dynamic(theta: f64, decay: f64, tolerance: f64, per_entry: bool) -> Model {
    Model::Dynamic {
        theta,
        decay,
        tolerance,
        per_entry,
        memory: HashMap::new(),
    }
}

fn herzfeld(per_entry: bool) -> Model {
    Model::Herzfeld {
        beta0: 0.5,
        sigma: 0.05,
        bins: 10,
        range: 10.0,
        per_entry,
        memory: HashMap::new(),
    }
}

#[test]
fn dynamic_with_defaults_is_the_papers_rule() {
    let updates = trace("dynamic", None, &[]);
    assert!(check("dynamic", &updates, dynamic(1.0, 1.0, 0.0, false)) > 10);
}

#[test]
fn dynamic_with_entry_scope_decay_and_tolerance_follows_its_formula() {
    let params = [("theta", 0.7), ("decay", 0.9), ("tolerance", 0.05)];
    let updates = trace("dynamic", Some(Scope::Entry), &params);
    let model = dynamic(0.7, 0.9, 0.05, true);
    assert!(check("dynamic entry", &updates, model) > 10);
    assert!(
        updates.iter().any(|u| u.n.fract() != 0.0),
        "a decaying memory has fractional counts"
    );
}

#[test]
fn constant_and_visit_count_follow_their_formulas() {
    check(
        "constant",
        &trace("constant", None, &[("beta", 0.3)]),
        Model::Constant(0.3),
    );
    let updates = trace("visit_count", None, &[]);
    assert!(check("visit_count", &updates, Model::VisitCount(1.0, 0.8)) > 10);
}

#[test]
fn kalman_follows_its_formula() {
    let model = Model::Kalman(0.01, 1.0, 1.0, HashMap::new());
    assert!(check("kalman", &trace("kalman", None, &[]), model) > 10);
}

#[test]
fn pearce_hall_follows_its_formula() {
    let model = Model::PearceHall([1.0, 0.3, 1.0, 3.0], HashMap::new());
    assert!(check("pearce_hall", &trace("pearce_hall", None, &[]), model) > 10);
}

#[test]
fn delta_bar_delta_follows_its_formula() {
    let model = Model::DeltaBarDelta([0.5, 0.05, 0.2, 0.7], HashMap::new());
    assert!(
        check(
            "delta_bar_delta",
            &trace("delta_bar_delta", None, &[]),
            model
        ) > 10
    );
}

#[test]
fn idbd_follows_its_formula() {
    let model = Model::Idbd(0.5, 0.01, HashMap::new());
    assert!(check("idbd", &trace("idbd", None, &[]), model) > 10);
}

#[test]
fn autostep_follows_its_formula() {
    let params = [("alpha0", 0.3), ("mu", 0.05), ("tau", 100.0)];
    let model = Model::Autostep([0.3, 0.05, 100.0], HashMap::new());
    assert!(check("autostep", &trace("autostep", None, &params), model) > 10);
}

#[test]
fn the_alpha_bound_is_the_constant_one_in_the_tabular_sms() {
    // One-hot features: ‖x‖² = 1 at every update, so α never leaves alpha0 = 1.
    let updates = trace("alpha_bound", None, &[]);
    assert_eq!(check("alpha_bound", &updates, Model::Constant(1.0)), 1);
}

#[test]
fn herzfeld_follows_its_formula_per_fsm_and_per_entry() {
    assert!(check("herzfeld", &trace("herzfeld", None, &[]), herzfeld(false)) > 3);
    let updates = trace("herzfeld", Some(Scope::Entry), &[]);
    assert!(check("herzfeld entry", &updates, herzfeld(true)) > 3);
}

/// Gives β = 2 from the `after`-th update on.
#[derive(Debug)]
struct Broken {
    after: u64,
    seen: u64,
}

impl LearningRatePolicy for Broken {
    fn name(&self) -> &str {
        "broken"
    }
    fn rate(&mut self, ctx: &UpdateContext<'_>) -> Result<Rate, PolicyFailure> {
        self.seen += 1;
        let beta = if self.seen > self.after { 2.0 } else { 0.5 };
        Ok(Rate::with_fsm_memory(beta, ctx))
    }
    fn snapshot(&self) -> Result<serde_json::Value, serde_json::Error> {
        Ok(serde_json::json!(self.seen))
    }
    fn restore(&mut self, state: serde_json::Value) -> Result<(), serde_json::Error> {
        self.seen = serde_json::from_value(state)?;
        Ok(())
    }
}

#[test]
fn a_beta_out_of_range_stops_the_run_with_an_error_naming_it() {
    let mut registry = PolicyRegistry::with_builtins();
    registry.register("broken", |_| Ok(Box::new(Broken { after: 40, seen: 0 })));
    let world = common::paper_world();
    let agent = agent("broken", None, &[]);
    let ctx = BuildContext::new(&agent, &world, 1, &registry).unwrap();
    let graph = lida_config::default_graph().config;
    let mut w = World::new(&world).unwrap();
    let mut collect = Collect::default();
    let error = run_with(
        Executor::new(&graph, &ctx).unwrap(),
        &mut w,
        &protocol(),
        &mut collect,
    )
    .unwrap_err();
    let RunError::Policy(invalid) = &error else {
        panic!("expected a policy error, got {error}");
    };
    assert_eq!(
        (invalid.policy.as_str(), &invalid.problem),
        ("broken", &PolicyProblem::OutOfRange(2.0))
    );
    let message = error.to_string();
    for part in [
        "`broken`",
        &format!("`{}`", invalid.fsm),
        "trial 0",
        "β = 2",
    ] {
        assert!(message.contains(part), "{message} should name {part}");
    }
    assert!(
        collect.0.len() >= 40 && collect.0.iter().all(|u| u.beta == 0.5),
        "updates before the bad one went through, the bad one did not"
    );
}
