//! Shortened versions of the lab's three tasks, each checking the direction its paper
//! reports: Sutton 1992 (IDBD beats the best LMS), Sutton & Barto Ex. 2.5 (a constant step size
//! beats sample averages on a drifting bandit), Herzfeld et al. 2014 (the paper's memory of
//! errors raises β where perturbations persist and lowers it where they switch).

use lida_core::config::LearningRateConfig;
use lida_lab::tasks::bandit::BanditSpec;
use lida_lab::tasks::herzfeld::HerzfeldSpec;
use lida_lab::tasks::tracking::TrackingSpec;
use lida_lab::{Outcome, TaskSpec};
use lida_sms::PolicyRegistry;

fn config(policy: &str, params: &[(&str, f64)]) -> LearningRateConfig {
    LearningRateConfig {
        params: params.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
        ..LearningRateConfig::named(policy)
    }
}

/// The mean of `score` over `seeds` runs of the task's first condition.
fn mean(task: &TaskSpec, policy: &LearningRateConfig, seeds: u64, score: &str) -> f64 {
    let registry = PolicyRegistry::with_builtins();
    let make = || registry.build(policy);
    let condition = &task.conditions()[0];
    let runs: Vec<Outcome> = (0..seeds).map(|s| task.run(condition, &make, s)).collect();
    for r in &runs {
        assert_eq!(r.failed, None, "{policy:?}");
    }
    runs.iter().map(|r| r.scores[score]).sum::<f64>() / seeds as f64
}

#[test]
fn idbd_beats_the_best_lms_on_sutton_1992_tracking() {
    let task = TaskSpec::Tracking(TrackingSpec {
        burn_in: 10_000,
        measure: 4_000,
        flip_every: 20,
    });
    let lms = mean(&task, &config("constant", &[("beta", 0.035)]), 2, "mse");
    let idbd = config("idbd", &[("beta0", 0.05), ("mu", 0.01)]);
    let idbd_mse = mean(&task, &idbd, 2, "mse");
    assert!(idbd_mse < 0.7 * lms, "IDBD {idbd_mse} vs LMS {lms}");
    assert!((2.5..4.5).contains(&lms), "LMS at α = 0.035: {lms}");
    let relevant = mean(&task, &idbd, 1, "beta_relevant");
    let irrelevant = mean(&task, &idbd, 1, "beta_irrelevant");
    assert!(
        relevant > 5.0 * irrelevant,
        "α relevant {relevant}, irrelevant {irrelevant}"
    );
}

#[test]
fn a_constant_step_beats_sample_averages_on_a_drifting_bandit() {
    let task = TaskSpec::Bandit(BanditSpec {
        arms: 10,
        steps: 10_000,
        epsilon: vec![0.1],
        walk_sd: 0.01,
        bins: 10,
    });
    let constant = config("constant", &[("beta", 0.1)]);
    let average = config("visit_count", &[("beta0", 1.0), ("omega", 1.0)]);
    let (c, a) = (
        mean(&task, &constant, 20, "avg_reward"),
        mean(&task, &average, 20, "avg_reward"),
    );
    assert!(c > a, "constant 0.1: {c}, sample average: {a}");
    let (c, a) = (
        mean(&task, &constant, 20, "optimal"),
        mean(&task, &average, 20, "optimal"),
    );
    assert!(c > a, "% optimal: constant 0.1: {c}, sample average: {a}");
}

#[test]
fn the_dynamic_rule_raises_beta_where_perturbations_persist() {
    let at = |z: f64| {
        let task = TaskSpec::Herzfeld(HerzfeldSpec {
            trials: 1000,
            z: vec![z],
            noise_sd: vec![0.0],
            bins: 10,
            bias: vec![],
        });
        mean(&task, &config("dynamic", &[("theta", 0.1)]), 3, "mean_beta")
    };
    let (persistent, switching) = (at(0.9), at(0.1));
    assert!(
        persistent > 0.8 && switching < 0.2,
        "β at z = 0.9: {persistent}, at z = 0.1: {switching}"
    );
}
