//! The supervisor's rules, one table of (event, commands) per story. A viewer's or a
//! stranger's token stopped a run at a58068f; so did the launched recorder's death go unnoticed
//! at the launch's exit.

use super::*;

const S: Duration = Duration::from_secs(1);

fn plan() -> Plan {
    Plan {
        components: ["environment", "sms", "attention"]
            .map(String::from)
            .to_vec(),
        remote: BTreeMap::new(),
        record: true,
        view: true,
        restart: false,
        ready_timeout: 5 * S,
        stall_timeout: 10 * S,
        peer_timeout: 30 * S,
        drain: Drain::Lockstep { expected: 2 },
    }
}

fn report() -> RunReport {
    RunReport {
        trials: Vec::new(),
        tracked_reward_curve: Vec::new(),
        tracked_reward_sum: 0.0,
        steps_run: 0,
        reward_updates: 0,
        broadcasts: 0,
        missed_updates: 0,
        dropped_messages: 0,
        codelet_wins: BTreeMap::new(),
        param_changes: Vec::new(),
    }
}

fn component(name: &str) -> Participant {
    Participant::Component(name.into())
}

/// What each command is, in a word (commands hold errors, which do not compare).
fn words(commands: &[Command]) -> Vec<String> {
    commands
        .iter()
        .map(|c| match c {
            Command::Start { recorder } => format!("start(recorder={recorder})"),
            Command::KillNodes { dead } => format!("kill({dead})"),
            Command::Respawn => "respawn".into(),
            Command::RemoveDeadShmNodes => "cleanup".into(),
            Command::Warn(_) => "warn".into(),
            Command::Dropped(_) => "dropped".into(),
            Command::Stalled => "stalled".into(),
            Command::Finish(_) => "finish".into(),
            Command::Fail(e) => format!("fail: {e}"),
        })
        .collect()
}

/// Feeds `steps` (seconds after the start, event, the commands expected in words).
fn run(supervisor: &mut Supervisor, t0: Instant, steps: Vec<(u64, Event, Vec<&str>)>) {
    for (i, (at, event, expected)) in steps.into_iter().enumerate() {
        let seen = words(&supervisor.on(event, t0 + Duration::from_millis(at * 100)));
        assert_eq!(seen, expected, "step {i}");
    }
}

fn all_up() -> Vec<(u64, Event, Vec<&'static str>)> {
    vec![
        (0, Event::Alive(component("environment")), vec![]),
        (0, Event::Alive(Participant::Recorder), vec![]),
        (0, Event::Alive(component("sms")), vec![]),
        (0, Event::Alive(Participant::Viewer), vec![]),
        (
            1,
            Event::Alive(component("attention")),
            vec!["start(recorder=true)"],
        ),
    ]
}

#[test]
fn tokens_name_participants_in_a_closed_set_and_strangers_are_none() {
    let graph = lida_config::default_graph().config;
    assert_eq!(
        Participant::of("sms", &graph, false, false),
        Some(component("sms"))
    );
    assert_eq!(
        Participant::of("launcher", &graph, false, false),
        Some(Participant::Launcher)
    );
    assert_eq!(
        Participant::of("recorder", &graph, true, false),
        Some(Participant::Recorder)
    );
    assert_eq!(
        Participant::of("viewer", &graph, false, true),
        Some(Participant::Viewer)
    );
    // Not launched here: a hand-started one's, or a stranger's.
    assert_eq!(Participant::of("recorder", &graph, false, false), None);
    assert_eq!(Participant::of("viewer", &graph, true, false), None);
    assert_eq!(Participant::of("stranger", &graph, true, true), None);
    assert_eq!(Participant::Recorder.name(), "recorder");
}

#[test]
fn the_run_starts_once_every_participant_is_up_and_strangers_change_nothing() {
    let t0 = Instant::now();
    let mut s = Supervisor::new(plan(), 0, t0);
    let mut steps = vec![(0, Event::Stranger, vec![])];
    steps.extend(all_up());
    steps.extend([
        (2, Event::Alive(component("sms")), vec![]),
        (2, Event::Stranger, vec![]),
        (3, Event::Output, vec![]),
        (3, Event::Report(report()), vec![]),
        (4, Event::Output, vec!["finish"]),
        (5, Event::Output, vec![]),
    ]);
    run(&mut s, t0, steps);
    assert_eq!(s.strangers(), 2);
    assert!(!s.recording_lost());
}

#[test]
fn a_dead_viewer_warns_and_the_run_goes_on() {
    let t0 = Instant::now();
    let mut s = Supervisor::new(plan(), 0, t0);
    let mut steps = all_up();
    steps.extend([
        (2, Event::Dead(Participant::Viewer), vec!["warn", "cleanup"]),
        (3, Event::Dead(Participant::Viewer), vec![]),
        (3, Event::Tick, vec![]),
        (3, Event::Output, vec![]),
        (3, Event::Output, vec![]),
        (4, Event::Report(report()), vec![]),
        (4, Event::Tick, vec!["finish"]),
    ]);
    run(&mut s, t0, steps);
}

#[test]
fn the_launched_recorders_death_is_remembered_as_data_lost() {
    let t0 = Instant::now();
    let mut s = Supervisor::new(plan(), 0, t0);
    let mut steps = all_up();
    steps.push((
        2,
        Event::Dead(Participant::Recorder),
        vec!["warn", "cleanup"],
    ));
    run(&mut s, t0, steps);
    assert!(s.recording_lost());
}

#[test]
fn not_up_in_time_names_who_is_missing_and_a_recorder_that_exits_first_fails() {
    let t0 = Instant::now();
    let mut s = Supervisor::new(plan(), 0, t0);
    run(
        &mut s,
        t0,
        vec![
            (0, Event::Alive(component("sms")), vec![]),
            (50, Event::Tick, vec![]),
            (
                51,
                Event::Tick,
                vec![
                    "fail: components not up after 5 s (--ready-timeout): attention, environment, recorder, viewer",
                ],
            ),
            (52, Event::Tick, vec![]),
        ],
    );
    let mut s = Supervisor::new(plan(), 0, t0);
    run(
        &mut s,
        t0,
        vec![(
            1,
            Event::RecorderExited("exit status: 1".into()),
            vec![
                "fail: the recorder exited before the run started (exit status: 1): nothing was run",
            ],
        )],
    );
}

#[test]
fn a_component_that_dies_fails_the_run_with_its_own_words_if_they_come() {
    let t0 = Instant::now();
    let mut s = Supervisor::new(plan(), 0, t0);
    let mut steps = all_up();
    steps.extend([
        (2, Event::Dead(component("attention")), vec![]),
        (3, Event::Tick, vec![]),
        (
            4,
            Event::Failed {
                component: "sms".into(),
                error: "bad input".into(),
            },
            vec!["fail: component `sms` failed: bad input"],
        ),
    ]);
    run(&mut s, t0, steps);
    let mut s = Supervisor::new(plan(), 0, t0);
    let mut steps = all_up();
    steps.extend([
        (2, Event::Dead(component("attention")), vec![]),
        (
            3,
            Event::Exited {
                components: "attention".into(),
                status: "exit status: 2".into(),
            },
            vec![],
        ),
        (11, Event::Tick, vec![]),
        (
            12,
            Event::Tick,
            vec!["fail: component `attention` died during the run (exit status: 2)"],
        ),
    ]);
    run(&mut s, t0, steps);
}

#[test]
fn unreachable_components_are_gathered_in_the_graphs_order() {
    let t0 = Instant::now();
    let mut plan = plan();
    plan.remote = [("sms", "h2"), ("attention", "h2")]
        .map(|(c, h)| (c.to_owned(), h.to_owned()))
        .into();
    let mut s = Supervisor::new(plan, 0, t0);
    let mut steps = all_up();
    steps.extend([
        (2, Event::Dead(component("attention")), vec![]),
        (3, Event::Dead(component("sms")), vec![]),
        (
            13,
            Event::Tick,
            vec![
                "fail: unreachable for more than the peer timeout (30 s), or dead: sms, attention \
             on h2 (their host's link to the router is down, or they exited)",
            ],
        ),
    ]);
    run(&mut s, t0, steps);
}

#[test]
fn a_restart_kills_waits_for_the_tokens_to_go_and_respawns() {
    let t0 = Instant::now();
    let mut plan = plan();
    plan.restart = true;
    let mut s = Supervisor::new(plan, 0, t0);
    let mut steps = all_up();
    steps.extend([
        (2, Event::Output, vec![]),
        (
            3,
            Event::Exited {
                components: "sms".into(),
                status: "signal: 9".into(),
            },
            vec!["warn", "kill(sms)"],
        ),
        (3, Event::Output, vec![]),
        (3, Event::Dead(component("sms")), vec![]),
        (3, Event::Dead(component("environment")), vec![]),
        (4, Event::Dead(component("attention")), vec!["respawn"]),
    ]);
    run(&mut s, t0, steps);
    assert!(
        !s.running(),
        "outputs of the killed generation do not count"
    );
    s.respawned(0, t0 + 5 * S);
    run(
        &mut s,
        t0,
        vec![
            (50, Event::Alive(component("environment")), vec![]),
            (50, Event::Alive(component("sms")), vec![]),
            (
                50,
                Event::Alive(component("attention")),
                vec!["start(recorder=true)"],
            ),
            (51, Event::Output, vec![]),
            (
                51,
                Event::Failed {
                    component: "sms".into(),
                    error: "x".into(),
                },
                vec![],
            ),
        ],
    );
}

#[test]
fn a_stall_is_named_in_lockstep_only_and_progress_resets_it() {
    let t0 = Instant::now();
    let mut s = Supervisor::new(plan(), 0, t0);
    let mut steps = all_up();
    steps.extend([
        (100, Event::Output, vec![]),
        (190, Event::TrialEnd, vec![]),
        (280, Event::Tick, vec![]),
        (291, Event::Tick, vec!["stalled"]),
    ]);
    run(&mut s, t0, steps);
    let mut free_run = plan();
    free_run.drain = Drain::FreeRun;
    let mut s = Supervisor::new(free_run, 0, t0);
    let mut steps = all_up();
    steps.extend([
        (900, Event::Tick, vec![]),
        (901, Event::Report(report()), vec![]),
        (902, Event::Output, vec![]),
        (903, Event::Tick, vec![]),
        (905, Event::Tick, vec!["finish"]),
    ]);
    run(&mut s, t0, steps);
    let mut off = plan();
    off.stall_timeout = Duration::ZERO;
    let mut s = Supervisor::new(off, 0, t0);
    let mut steps = all_up();
    steps.push((900, Event::Tick, vec![]));
    run(&mut s, t0, steps);
}

#[test]
fn a_lockstep_drain_without_every_output_ends_after_5_s_with_a_warning() {
    let t0 = Instant::now();
    let mut s = Supervisor::new(plan(), 0, t0);
    let mut steps = all_up();
    steps.extend([
        (2, Event::Report(report()), vec![]),
        (3, Event::Report(report()), vec!["dropped"]),
        (50, Event::Tick, vec![]),
        (53, Event::Tick, vec!["warn", "finish"]),
    ]);
    run(&mut s, t0, steps);
}
