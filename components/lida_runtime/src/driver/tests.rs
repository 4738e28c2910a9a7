use super::*;
use lida_core::RunId;

const STEP_NS: u64 = 20_000_000;

fn protocol(trials: u32, steps: u32) -> Protocol {
    Protocol {
        run_id: RunId::new("driver-test"),
        trials,
        steps,
        sample_every: 1,
        ..Protocol::default()
    }
}

fn driver(trials: u32, steps: u32) -> ProtocolDriver {
    ProtocolDriver::new(protocol(trials, steps), STEP_NS, 0)
}

fn reward(_stamp: &Stamp, value: f64) -> RewardEvent {
    RewardEvent {
        fsm: 0,
        reward: value,
        update: None,
        codelet: None,
    }
}

fn outcome<'a>(
    stamp: &'a Stamp,
    reward: Option<&'a RewardEvent>,
    command: Option<usize>,
) -> Outcome<'a> {
    Outcome {
        stamp,
        broadcast: true,
        reward,
        command,
        codelet: None,
    }
}

/// Runs the whole protocol lockstep with an agent that commands `7` on every cycle but the
/// closing one and earns 1.0 on every cycle; returns every action said.
fn run_lockstep(driver: &mut ProtocolDriver) -> Vec<Action> {
    let mut actions = Vec::new();
    loop {
        let action = driver.next_action().expect("an action");
        actions.push(action.clone());
        match action {
            Action::Sense(stamp) => {
                let earned = reward(&stamp, 1.0);
                let command = (!stamp.closing).then_some(7);
                driver
                    .outcome(outcome(&stamp, Some(&earned), command))
                    .expect("its own outcome");
            }
            Action::EndTrial { .. } => {
                driver.end_trial(TrialMetrics::default()).expect("metrics");
            }
            Action::Finished => return actions,
            Action::ResetWorld { .. } | Action::Apply { .. } => {}
        }
    }
}

fn sensed(actions: &[Action]) -> Vec<Stamp> {
    actions
        .iter()
        .filter_map(|a| match a {
            Action::Sense(s) => Some(s.clone()),
            _ => None,
        })
        .collect()
}

#[test]
fn no_trial_finishes_at_once_and_stays_finished() {
    let mut d = driver(0, 5);
    assert_eq!(d.next_action(), Ok(Action::Finished));
    assert_eq!(d.next_action(), Ok(Action::Finished));
    let report = d.finish();
    assert!(report.trials.is_empty());
    assert_eq!(report.steps_run, 0);
}

#[test]
fn zero_steps_is_one_closing_cycle_per_trial() {
    let mut d = driver(2, 0);
    let p = d.protocol().clone();
    let actions = run_lockstep(&mut d);
    assert_eq!(
        actions,
        vec![
            Action::ResetWorld { trial: 0 },
            Action::Sense(p.stamp(0, 0, 0)),
            Action::EndTrial {
                stamp: p.stamp(0, 0, 0)
            },
            Action::ResetWorld { trial: 1 },
            Action::Sense(p.stamp(1, 0, STEP_NS)),
            Action::EndTrial {
                stamp: p.stamp(1, 0, STEP_NS)
            },
            Action::Finished,
        ]
    );
    assert!(sensed(&actions).iter().all(|s| s.closing));
    let report = d.finish();
    assert_eq!(report.steps_run, 0);
    assert_eq!(report.trials.len(), 2);
    assert!(report.trials.iter().all(|t| t.steps == 0));
}

#[test]
fn each_trial_has_steps_plus_one_cycles_the_last_one_closing() {
    let mut d = driver(2, 3);
    let p = d.protocol().clone();
    let actions = run_lockstep(&mut d);
    let stamps = sensed(&actions);
    assert_eq!(stamps.len(), 8);
    for (cycle, stamp) in stamps.iter().enumerate() {
        let (trial, step) = (cycle as u32 / 4, cycle as u32 % 4);
        // Virtual time runs on across trials: cycles × step_ns.
        assert_eq!(*stamp, p.stamp(trial, step, cycle as u64 * STEP_NS));
        assert_eq!(stamp.closing, step == 3);
    }
    // A command follows every cycle but the closing one; a trial ends right after it.
    for pair in actions.windows(2) {
        if let Action::Sense(s) = &pair[0] {
            match &pair[1] {
                Action::Apply { stamp, command } => {
                    assert!(!s.closing);
                    assert_eq!((stamp, *command), (s, Some(7)));
                }
                Action::EndTrial { stamp } => assert!(stamp.closing && stamp == s),
                other => panic!("after a sense: {other:?}"),
            }
        }
    }
    let applied = actions
        .iter()
        .filter(|a| matches!(a, Action::Apply { .. }))
        .count();
    assert_eq!(applied, 6);
    let report = d.finish();
    assert_eq!(report.steps_run, 6);
    assert_eq!(report.broadcasts, 8);
    // Every cycle earned 1.0 for the tracked FSM, the closing ones too.
    assert_eq!(report.tracked_reward_sum, 8.0);
    assert_eq!(
        report.trials.iter().map(|t| t.steps).collect::<Vec<_>>(),
        [3, 3]
    );
}

#[test]
fn an_out_of_step_outcome_is_an_error_and_changes_nothing() {
    let mut d = driver(1, 2);
    assert_eq!(d.next_action(), Ok(Action::ResetWorld { trial: 0 }));
    let Ok(Action::Sense(stamp)) = d.next_action() else {
        panic!("a sense first");
    };
    let later = d.protocol().stamp(0, 1, STEP_NS);
    assert_eq!(
        d.outcome(outcome(&later, None, Some(1))),
        Err(DriverError::OutOfStep {
            trial: 0,
            step: 1,
            awaited_trial: 0,
            awaited_step: 0,
        })
    );
    assert_eq!(d.report().broadcasts, 0, "nothing accounted");
    d.outcome(outcome(&stamp, None, Some(2)))
        .expect("the right one");
    assert_eq!(
        d.next_action(),
        Ok(Action::Apply {
            stamp,
            command: Some(2)
        })
    );
}

#[test]
fn calls_that_do_not_fit_the_state_are_errors() {
    let mut d = driver(1, 0);
    let stamp = d.protocol().stamp(0, 0, 0);
    assert!(matches!(
        d.outcome(outcome(&stamp, None, None)),
        Err(DriverError::OutOfOrder {
            call: "outcome",
            ..
        })
    ));
    assert!(matches!(
        d.end_trial(TrialMetrics::default()),
        Err(DriverError::OutOfOrder {
            call: "end_trial",
            ..
        })
    ));
    d.next_action().expect("reset");
    d.next_action().expect("sense");
    assert!(matches!(
        d.next_action(),
        Err(DriverError::OutOfOrder {
            call: "next_action",
            ..
        })
    ));
    d.outcome(outcome(&stamp, None, None)).expect("outcome");
    assert!(matches!(d.next_action(), Ok(Action::EndTrial { .. })));
    assert!(matches!(
        d.next_action(),
        Err(DriverError::OutOfOrder {
            call: "next_action",
            ..
        })
    ));
    let trial = d.end_trial(TrialMetrics::default()).expect("metrics");
    assert_eq!(trial.trial, 0);
    assert_eq!(d.next_action(), Ok(Action::Finished));
    assert_eq!(
        d.outcome(outcome(&stamp, None, None)),
        Err(DriverError::AfterEnd { call: "outcome" })
    );
    assert_eq!(
        d.end_cycle(),
        Err(DriverError::AfterEnd { call: "end_cycle" })
    );
    assert_eq!(
        d.account(outcome(&stamp, None, None)),
        Err(DriverError::AfterEnd { call: "account" })
    );
}

#[test]
fn free_run_applies_the_newest_command_of_the_current_trial() {
    let mut d = driver(2, 1);
    let p = d.protocol().clone();
    assert_eq!(d.next_action(), Ok(Action::ResetWorld { trial: 0 }));
    let Ok(Action::Sense(first)) = d.next_action() else {
        panic!("a sense first");
    };
    d.account(outcome(&first, None, Some(2))).expect("account");
    d.account(outcome(&first, None, Some(3))).expect("account");
    // An output without a command does not cancel the newest one.
    d.account(outcome(&first, None, None)).expect("account");
    d.end_cycle().expect("time up");
    assert_eq!(
        d.next_action(),
        Ok(Action::Apply {
            stamp: first,
            command: Some(3)
        })
    );
    // The closing cycle: no output in time, and the trial ends all the same.
    assert_eq!(d.next_action(), Ok(Action::Sense(p.stamp(0, 1, STEP_NS))));
    d.end_cycle().expect("time up");
    assert!(matches!(d.next_action(), Ok(Action::EndTrial { .. })));
    d.end_trial(TrialMetrics::default()).expect("metrics");
    assert_eq!(d.next_action(), Ok(Action::ResetWorld { trial: 1 }));
    let Ok(Action::Sense(second)) = d.next_action() else {
        panic!("a sense");
    };
    // A late output of the last trial is accounted, but its command is not applied.
    let late = p.stamp(0, 1, STEP_NS);
    let earned = reward(&late, 0.5);
    d.account(outcome(&late, Some(&earned), Some(5)))
        .expect("account");
    d.end_cycle().expect("time up");
    assert_eq!(
        d.next_action(),
        Ok(Action::Apply {
            stamp: second,
            command: None
        })
    );
    assert_eq!(d.report().broadcasts, 4);
    assert_eq!(d.report().tracked_reward_sum, 0.5);
}

#[test]
fn end_trial_reports_the_trial_with_its_metrics() {
    let mut d = driver(1, 1);
    let metrics = TrialMetrics {
        box_distance_m: 1.5,
        steps: 1,
        ..TrialMetrics::default()
    };
    loop {
        match d.next_action().expect("an action") {
            Action::Sense(stamp) => {
                let earned = reward(&stamp, 2.0);
                d.outcome(outcome(&stamp, Some(&earned), Some(0)))
                    .expect("outcome");
            }
            Action::EndTrial { .. } => {
                let trial = d.end_trial(metrics.clone()).expect("metrics");
                assert_eq!(trial.metrics, metrics);
                assert_eq!((trial.trial, trial.steps), (0, 1));
                assert_eq!(trial.tracked_reward_sum, 4.0);
            }
            Action::Finished => break,
            _ => {}
        }
    }
    let report = d.finish();
    assert_eq!(report.trials.len(), 1);
    assert_eq!(report.tracked_reward_curve, vec![4.0]);
}
