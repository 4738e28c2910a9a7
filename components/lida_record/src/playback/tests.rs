use super::*;

const MS: u64 = 1_000_000;

/// Eleven messages, one every 50 ms of log time from 1 s, alternating two channels.
fn player(now: Instant) -> Player {
    let messages = (0..11)
        .rev()
        .map(|i| Recorded {
            channel: (i % 2) as usize,
            log_time: 1000 * MS + i * 50 * MS,
            data: vec![i as u8],
        })
        .collect();
    Player::new(messages, now).unwrap()
}

fn sent(p: &mut Player, now: Instant) -> Vec<u64> {
    let mut times = Vec::new();
    p.advance(now, &mut |m| times.push(m.log_time));
    times
}

fn request(command: PlaybackCommand, speed: f32, seek: Option<u64>) -> PlaybackControlRequest {
    PlaybackControlRequest {
        playback_command: command,
        playback_speed: speed,
        seek_time: seek,
        request_id: "r".into(),
    }
}

fn ms(n: u64) -> Duration {
    Duration::from_millis(n)
}

#[test]
fn it_starts_paused_at_the_first_message_and_sorts_by_log_time() {
    let t0 = Instant::now();
    let mut p = player(t0);
    assert_eq!(p.range(), (1000 * MS, 1500 * MS));
    assert_eq!(p.status(), PlaybackStatus::Paused);
    assert!(sent(&mut p, t0 + ms(1000)).is_empty());
    p.start(1.0, t0);
    assert_eq!(sent(&mut p, t0), vec![1000 * MS]);
    assert_eq!(sent(&mut p, t0 + ms(100)), vec![1050 * MS, 1100 * MS]);
    let wait = p.advance(t0 + ms(120), &mut |_| {}).wait;
    assert_eq!(wait, Some(ms(30)));
}

#[test]
fn a_pause_holds_the_clock_and_sends_nothing() {
    let t0 = Instant::now();
    let mut p = player(t0);
    p.start(1.0, t0);
    sent(&mut p, t0 + ms(60));
    let state = p.control(&request(PlaybackCommand::Pause, 1.0, None), t0 + ms(120));
    assert_eq!(state.status, PlaybackStatus::Paused);
    assert_eq!(state.current_time, 1120 * MS);
    assert_eq!(state.request_id.as_deref(), Some("r"));
    assert!(!state.did_seek);
    assert!(sent(&mut p, t0 + ms(10_000)).is_empty());
    assert_eq!(p.clock(t0 + ms(10_000)), 1120 * MS);
    // Playing again goes on from where it paused: 1.1 s was due, not sent, before the pause.
    p.control(&request(PlaybackCommand::Play, 1.0, None), t0 + ms(20_000));
    assert_eq!(sent(&mut p, t0 + ms(20_000)), vec![1100 * MS]);
    assert_eq!(sent(&mut p, t0 + ms(20_030)), vec![1150 * MS]);
}

#[test]
fn a_seek_lands_on_the_first_message_at_or_after_it() {
    let t0 = Instant::now();
    let mut p = player(t0);
    let state = p.control(
        &request(PlaybackCommand::Pause, 1.0, Some(1275 * MS)),
        t0 + ms(5),
    );
    assert!(state.did_seek);
    assert_eq!(state.current_time, 1275 * MS);
    assert!(sent(&mut p, t0 + ms(500)).is_empty());
    p.control(&request(PlaybackCommand::Play, 4.0, None), t0 + ms(1000));
    let wait = p.advance(t0 + ms(1000), &mut |_| {}).wait.unwrap();
    assert_eq!(wait, Duration::from_nanos(6_250_000));
    assert_eq!(sent(&mut p, t0 + ms(1000) + wait), vec![1300 * MS]);
    // Back, to a message's own time: that message is next.
    p.control(
        &request(PlaybackCommand::Play, 1.0, Some(1050 * MS)),
        t0 + ms(2000),
    );
    assert_eq!(sent(&mut p, t0 + ms(2000)), vec![1050 * MS]);
    // Outside the range: clamped to it.
    let state = p.control(
        &request(PlaybackCommand::Pause, 1.0, Some(0)),
        t0 + ms(3000),
    );
    assert_eq!(state.current_time, 1000 * MS);
}

#[test]
fn four_times_the_speed_moves_the_clock_four_times_as_far() {
    let t0 = Instant::now();
    let mut p = player(t0);
    p.control(&request(PlaybackCommand::Play, 4.0, None), t0);
    assert_eq!(p.clock(t0 + ms(100)), 1400 * MS);
    assert_eq!(sent(&mut p, t0 + ms(50)).len(), 5);
    // A change of speed keeps the clock where it is.
    p.control(&request(PlaybackCommand::Play, 1.0, None), t0 + ms(50));
    assert_eq!(p.clock(t0 + ms(50)), 1200 * MS);
    assert_eq!(p.clock(t0 + ms(100)), 1250 * MS);
    // A client's speed of 0 or not a number is the slowest there is.
    let state = p.control(
        &request(PlaybackCommand::Play, f32::NAN, None),
        t0 + ms(100),
    );
    assert_eq!(state.playback_speed, MIN_SPEED as f32);
}

#[test]
fn the_end_is_said_once_and_only_a_seek_leaves_it() {
    let t0 = Instant::now();
    let mut p = player(t0);
    p.start(1.0, t0);
    let end = p.advance(t0 + ms(600), &mut |_| {});
    assert_eq!((end.sent, end.ended, end.wait), (11, true, None));
    assert_eq!(p.status(), PlaybackStatus::Ended);
    assert_eq!(p.state(t0, None, false).current_time, 1500 * MS);
    assert_eq!(p.advance(t0 + ms(700), &mut |_| {}), Advance::default());
    let state = p.control(&request(PlaybackCommand::Play, 1.0, None), t0 + ms(800));
    assert_eq!(state.status, PlaybackStatus::Ended);
    let state = p.control(
        &request(PlaybackCommand::Play, 1.0, Some(1000 * MS)),
        t0 + ms(900),
    );
    assert_eq!(state.status, PlaybackStatus::Playing);
    assert_eq!(sent(&mut p, t0 + ms(900)), vec![1000 * MS]);
}

#[test]
fn unpaced_playback_sends_everything_at_once_unless_a_client_took_control() {
    let t0 = Instant::now();
    let mut p = player(t0);
    p.start(0.0, t0);
    assert_eq!(sent(&mut p, t0).len(), 11);
    let mut p = player(t0);
    p.control(&request(PlaybackCommand::Pause, 1.0, None), t0);
    p.start(0.0, t0);
    assert!(p.controlled());
    assert_eq!(p.status(), PlaybackStatus::Paused);
    assert!(Player::new(Vec::new(), t0).is_none());
}
