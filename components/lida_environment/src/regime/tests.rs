//! The regime process switches at block ends only, with probability 1 − stay_probability,
//! from streams that depend on (seed, regime, trial) alone.

use super::*;
use lida_core::config::Regime;

fn changes(regimes: &[(&str, u32, f64)]) -> Changes {
    Changes {
        events: Vec::new(),
        regimes: regimes
            .iter()
            .map(|&(name, block_steps, stay_probability)| Regime {
                name: name.into(),
                block_steps,
                stay_probability,
                settings: Vec::new(),
            })
            .collect(),
    }
}

/// Switches of regime 0 over `blocks` blocks of `block` steps, in trials of `per_trial`
/// blocks; also checks that nothing switches inside a block.
fn count_switches(stay: f64, block: u32, blocks: u32, per_trial: u32, seed: u64) -> u32 {
    let mut regimes = RegimeSwitches::new(&changes(&[("r", block, stay)]));
    let mut switches = 0;
    for trial in 0..blocks / per_trial {
        regimes.start_trial(seed, trial);
        assert_eq!(regimes.switched(), [false], "each trial starts in base");
        for step in 1..=per_trial * block {
            let before = regimes.switched()[0];
            let changed = regimes.step(step);
            assert_eq!(changed, before != regimes.switched()[0]);
            if changed {
                assert_eq!(step % block, 0, "switches only at a block's end");
                switches += 1;
            }
        }
    }
    switches
}

/// The two-sided 99% interval of a Binomial(n, p) count (normal approximation with
/// continuity correction; n·p·(1 − p) ≥ 90 here, where it is accurate).
fn interval99(n: u32, p: f64) -> (f64, f64) {
    let (n, z) = (f64::from(n), 2.575_829);
    let sd = (n * p * (1.0 - p)).sqrt();
    (n * p - z * sd - 0.5, n * p + z * sd + 0.5)
}

#[test]
fn switching_frequency_is_one_minus_stay_over_10000_blocks() {
    for (stay, block, per_trial, seed) in [
        (0.9, 50, 10, 3),
        (0.9, 1, 10_000, 11),
        (0.5, 50, 500, 7),
        (0.99, 5, 100, 1),
    ] {
        let n = 10_000;
        let switches = count_switches(stay, block, n, per_trial, seed);
        let (lo, hi) = interval99(n, 1.0 - stay);
        let s = f64::from(switches);
        assert!(
            lo <= s && s <= hi,
            "stay {stay}: {switches} switches in {n} blocks, 99% interval [{lo:.1}, {hi:.1}]"
        );
    }
}

#[test]
fn certain_stays_never_switch_and_certain_leaves_always_do() {
    assert_eq!(count_switches(1.0, 10, 1000, 100, 0), 0);
    assert_eq!(count_switches(0.0, 10, 1000, 100, 0), 1000);
}

#[test]
fn streams_depend_on_seed_regime_and_trial_only() {
    let run = |regimes: &[(&str, u32, f64)], seed: u64, trial: u32| {
        let mut r = RegimeSwitches::new(&changes(regimes));
        r.start_trial(seed, trial);
        (1..=2000)
            .map(|step| {
                r.step(step);
                r.switched()[0]
            })
            .collect::<Vec<bool>>()
    };
    let a = run(&[("a", 1, 0.5)], 5, 2);
    assert_eq!(a, run(&[("a", 1, 0.5)], 5, 2), "same seed and trial");
    assert_eq!(
        a,
        run(&[("a", 1, 0.5), ("b", 1, 0.5)], 5, 2),
        "b draws from its own stream"
    );
    assert_ne!(a, run(&[("a", 1, 0.5)], 5, 3), "another trial");
    assert_ne!(a, run(&[("a", 1, 0.5)], 6, 2), "another seed");
    assert_ne!(a, run(&[("c", 1, 0.5)], 5, 2), "another regime");
}

#[test]
fn the_trace_labels_each_step_as_the_process_runs() {
    let c = changes(&[("mirror", 3, 0.5), ("slow", 4, 0.5)]);
    let mut trace = RegimeTrace {
        switches: RegimeSwitches::new(&c),
        changes: c.clone(),
        seed: 9,
        trial: None,
        labels: Vec::new(),
    };
    let mut process = RegimeSwitches::new(&c);
    let mut seen = std::collections::BTreeSet::new();
    for trial in [0, 1, 0] {
        process.start_trial(9, trial);
        for step in 0..200 {
            process.step(step);
            let label = trace.label(trial, step).to_owned();
            assert_eq!(
                label,
                c.label(process.switched()),
                "trial {trial} step {step}"
            );
            seen.insert(label);
        }
    }
    let expected = ["base", "mirror", "mirror+slow", "slow"];
    assert_eq!(seen.into_iter().collect::<Vec<_>>(), expected);
}
