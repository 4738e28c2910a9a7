//! Interactive playback of a recording's Foxglove channels (`lida replay F.mcap --view`), the
//! way Foxglove's WebSocket protocol defines it: the server advertises `PlaybackControl` with
//! the data's start and end times, a client asks to play, pause, seek or change the speed, and
//! the server answers each request with its `PlaybackState` and says every change of its own
//! (started, ended, a client joined). Time is the recording's virtual time: every message goes
//! out with its recorded log time, and the playback clock runs at `speed` virtual seconds per
//! wall second.
//!
//! [`Player`] is the clock and position over the recorded messages, a plain state machine
//! given the wall instants from outside (its tests need no server and no sleep); [`play`] is
//! the loop that sends what is due through a [`ViewServer`].

use crate::serve::ViewServer;
use crate::view::ViewChannel;
use foxglove::websocket::{PlaybackCommand, PlaybackControlRequest, PlaybackState, PlaybackStatus};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// The slowest speed a client may ask for (as the SDK's own player); slower or not a number
/// is taken as this.
pub const MIN_SPEED: f64 = 0.01;
/// The loop wakes at least this often, so that a new client or a changed request is served
/// promptly.
const TICK: Duration = Duration::from_millis(10);
/// How often the server's time goes to the clients while it moves (Foxglove's clock).
const TIME_PERIOD: Duration = Duration::from_millis(33);

/// One recorded message of a drawn channel.
#[derive(Clone, Debug)]
pub struct Recorded {
    /// Its channel, an index into the channels served.
    pub channel: usize,
    /// Its log time (the recording's virtual time), ns.
    pub log_time: u64,
    /// Its bytes as recorded.
    pub data: Vec<u8>,
}

/// The playback clock and position over a recording's messages, in log-time order.
#[derive(Debug)]
pub struct Player {
    messages: Vec<Recorded>,
    range: (u64, u64),
    /// The next message to send.
    next: usize,
    status: PlaybackStatus,
    /// Virtual seconds per wall second; 0: unpaced (everything is due at once).
    speed: f64,
    /// The clock at `anchor` (while paused: the clock).
    position: u64,
    anchor: Instant,
    /// Whether a client has sent a request (the replay then waits for it at the end).
    controlled: bool,
}

impl Player {
    /// A player of `messages` (sorted here by log time, ties in their order), paused at the
    /// first; `None` if there are none.
    pub fn new(mut messages: Vec<Recorded>, now: Instant) -> Option<Self> {
        messages.sort_by_key(|m| m.log_time);
        let range = (messages.first()?.log_time, messages.last()?.log_time);
        Some(Self {
            messages,
            range,
            next: 0,
            status: PlaybackStatus::Paused,
            speed: 1.0,
            position: range.0,
            anchor: now,
            controlled: false,
        })
    }

    /// The first and last log time, ns (the server's data start and end).
    pub fn range(&self) -> (u64, u64) {
        self.range
    }

    /// Whether a client has controlled the playback.
    pub fn controlled(&self) -> bool {
        self.controlled
    }

    /// The status now.
    pub fn status(&self) -> PlaybackStatus {
        self.status
    }

    /// Starts playing at `speed` (0: unpaced) unless a client has taken control already.
    pub fn start(&mut self, speed: f64, now: Instant) {
        if self.controlled {
            return;
        }
        self.speed = if speed.is_finite() {
            speed.max(0.0)
        } else {
            1.0
        };
        self.play(now);
    }

    /// The playback clock at `now`, ns of log time.
    pub fn clock(&self, now: Instant) -> u64 {
        if self.status != PlaybackStatus::Playing || self.speed == 0.0 {
            return self.position;
        }
        let elapsed = now.saturating_duration_since(self.anchor).as_nanos() as f64 * self.speed;
        self.position
            .saturating_add(elapsed as u64)
            .min(self.range.1)
    }

    /// The state at `now`, answering `request_id` if given.
    pub fn state(&self, now: Instant, request_id: Option<String>, did_seek: bool) -> PlaybackState {
        PlaybackState {
            status: self.status,
            current_time: self.clock(now),
            playback_speed: self.speed as f32,
            did_seek,
            request_id,
        }
    }

    /// Carries out a client's request at `now` (a seek first, then the speed, then play or
    /// pause) and returns the state that answers it.
    pub fn control(&mut self, request: &PlaybackControlRequest, now: Instant) -> PlaybackState {
        self.controlled = true;
        let did_seek = request.seek_time.is_some();
        if let Some(t) = request.seek_time {
            self.seek(t, now);
        }
        self.set_speed(f64::from(request.playback_speed), now);
        match request.playback_command {
            PlaybackCommand::Play => self.play(now),
            PlaybackCommand::Pause => self.pause(now),
        }
        self.state(now, Some(request.request_id.clone()), did_seek)
    }

    fn play(&mut self, now: Instant) {
        // At the end only a seek starts it again (Foxglove seeks to the start, then plays).
        if self.status == PlaybackStatus::Ended {
            return;
        }
        if self.status != PlaybackStatus::Playing {
            self.anchor = now;
            self.status = PlaybackStatus::Playing;
        }
    }

    fn pause(&mut self, now: Instant) {
        if self.status == PlaybackStatus::Playing {
            self.position = self.clock(now);
            self.status = PlaybackStatus::Paused;
        }
    }

    fn set_speed(&mut self, speed: f64, now: Instant) {
        self.position = self.clock(now);
        self.anchor = now;
        self.speed = if speed.is_finite() {
            speed.max(MIN_SPEED)
        } else {
            MIN_SPEED
        };
    }

    /// Moves to log time `t` (within the range): the next message is the first at or after
    /// it. An ended playback is paused there.
    fn seek(&mut self, t: u64, now: Instant) {
        let t = t.clamp(self.range.0, self.range.1);
        self.position = t;
        self.anchor = now;
        self.next = self.messages.partition_point(|m| m.log_time < t);
        if self.status == PlaybackStatus::Ended {
            self.status = PlaybackStatus::Paused;
        }
    }

    /// Hands every message due at `now` to `send`, in order. Says whether the playback ended
    /// just now, and how long until the next message is due (`None`: nothing is, until a
    /// request).
    pub fn advance(&mut self, now: Instant, send: &mut dyn FnMut(&Recorded)) -> Advance {
        if self.status != PlaybackStatus::Playing {
            return Advance::default();
        }
        let clock = self.clock(now);
        let mut sent = 0;
        while let Some(m) = self.messages.get(self.next) {
            if self.speed > 0.0 && m.log_time > clock {
                let wait = (m.log_time - clock) as f64 / self.speed;
                return Advance {
                    sent,
                    ended: false,
                    wait: Some(Duration::from_nanos(wait.ceil() as u64)),
                };
            }
            send(m);
            sent += 1;
            if self.speed == 0.0 {
                self.position = m.log_time;
            }
            self.next += 1;
        }
        self.status = PlaybackStatus::Ended;
        self.position = self.range.1;
        Advance {
            sent,
            ended: true,
            wait: None,
        }
    }
}

/// What one [`Player::advance`] did.
#[derive(Debug, Default, PartialEq, Eq)]
pub struct Advance {
    /// Messages sent.
    pub sent: usize,
    /// The playback reached the end of the data.
    pub ended: bool,
    /// How long until the next message is due.
    pub wait: Option<Duration>,
}

/// A [`Player`] shared between the server's listener (requests) and the [`play`] loop.
pub type SharedPlayer = Arc<Mutex<Player>>;

/// Locks the player (a panic elsewhere poisons nothing that matters here).
pub fn lock(player: &SharedPlayer) -> MutexGuard<'_, Player> {
    player
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// How [`play`] starts by itself.
#[derive(Clone, Copy, Debug)]
pub struct AutoStart {
    /// The speed (0: unpaced).
    pub speed: f64,
    /// Only once a client has subscribed (and its other subscriptions have settled).
    pub wait: bool,
}

/// Plays `player` through `server` (whose channels are `channels`, by the messages' index),
/// starting it at `auto` unless a client takes control first, until `stop` says so or the
/// playback is over: at the end of the data if no client ever
/// controlled it; else once no client has been connected for [`LINGER`](crate::serve::LINGER)
/// (a controlling client may seek back after the end). Returns the messages sent.
///
/// Messages are sent while the player is locked, so a pause answered holds: nothing is sent
/// after it until the next request.
pub fn play(
    server: &mut ViewServer,
    player: &SharedPlayer,
    channels: &[ViewChannel],
    auto: AutoStart,
    stop: &dyn Fn() -> bool,
) -> u64 {
    let mut shown = 0u64;
    let mut last_time = (None::<Instant>, u64::MAX);
    let mut alone_since = None::<Instant>;
    let mut to_start = true;
    while !stop() {
        let now = Instant::now();
        let (advance, clock, controlled, ended) = {
            let mut p = lock(player);
            if to_start && (!auto.wait || server.settled()) {
                p.start(auto.speed, now);
                to_start = false;
            }
            let advance = p.advance(now, &mut |m| {
                server.log_at(&channels[m.channel], m.log_time, &m.data);
            });
            if advance.ended || server.take_new_client() {
                server.broadcast_state(p.state(now, None, false));
            }
            let ended = p.status() == PlaybackStatus::Ended;
            (advance, p.clock(now), p.controlled(), ended)
        };
        shown += advance.sent as u64;
        if clock != last_time.1 && last_time.0.is_none_or(|t| t.elapsed() >= TIME_PERIOD) {
            server.broadcast_time(clock);
            last_time = (Some(now), clock);
        }
        alone_since = match server.clients() {
            0 => alone_since.or(Some(now)),
            _ => None,
        };
        let deserted = alone_since.is_some_and(|t| t.elapsed() >= crate::serve::LINGER);
        if (ended && !controlled) || (controlled && deserted) {
            break;
        }
        std::thread::sleep(advance.wait.map_or(TICK, |w| w.min(TICK)));
    }
    shown
}

#[cfg(test)]
mod tests;
