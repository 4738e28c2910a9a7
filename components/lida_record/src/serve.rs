//! The live viewer: a Foxglove WebSocket server (the SDK's `WebSocketServer`) serving the
//! [`Drawer`]'s channels, fed from a run's observer or its bus on a thread of its own.
//!
//! The run never waits for it: [`ViewFeed::send`] hands a message to the viewer's thread if
//! there is room in its queue and drops it otherwise, and the SDK keeps at most a bounded
//! backlog per client, dropping the oldest. Watching therefore changes nothing of the run.

use crate::playback::{self, SharedPlayer};
use crate::view::{Drawer, Input, ViewChannel};
use foxglove::websocket::{
    Capability, ChannelView, Client, ParameterHandler, PlaybackControlRequest, PlaybackState,
    ServerListener,
};
use foxglove::{
    ChannelBuilder, Context, PartialMetadata, RawChannel, WebSocketServer, WebSocketServerHandle,
};
use lida_runtime::{CycleMessages, Observer, TrialReport};
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, mpsc};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// The port Foxglove connects to by default.
pub const DEFAULT_PORT: u16 = 8765;
/// Messages waiting for the viewer's thread at most; more are dropped.
const QUEUE: usize = 16 * 1024;
/// With `wait`, how long after a client's first subscription the run waits for its others
/// (Foxglove subscribes to what its panels show all at once, when it connects).
pub const SETTLE: Duration = Duration::from_millis(500);
/// After the run, how long the server stays up for its clients to read what is queued (it
/// stops sooner once they have all disconnected).
pub const LINGER: Duration = Duration::from_secs(2);

/// The live viewer could not start.
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    /// The WebSocket server did not start (the port is taken, say).
    #[error("cannot serve Foxglove on {host}:{port}: {reason}")]
    Serve {
        /// The host.
        host: String,
        /// The port asked for.
        port: u16,
        /// What the SDK said.
        reason: String,
    },
    /// A channel could not be made.
    #[error("Foxglove channel {topic}: {reason}")]
    Channel {
        /// Its topic.
        topic: String,
        /// What the SDK said.
        reason: String,
    },
    /// The viewer's thread did not start.
    #[error("starting the viewer's thread: {0}")]
    Thread(#[from] std::io::Error),
}

/// The server's listener: when its clients subscribed, whether one has just connected, and
/// the player its playback requests go to.
#[derive(Default)]
struct Listener {
    first: Mutex<Option<Instant>>,
    last: Mutex<Option<Instant>>,
    /// A client connected since [`ViewServer::take_new_client`] last looked.
    connected: AtomicBool,
    player: Option<SharedPlayer>,
}

impl ServerListener for Listener {
    fn on_subscribe(&self, _client: Client, _channel: ChannelView) {
        let now = Instant::now();
        if let Ok(mut first) = self.first.lock() {
            first.get_or_insert(now);
        }
        if let Ok(mut last) = self.last.lock() {
            *last = Some(now);
        }
    }

    fn on_client_connect(&self) {
        self.connected.store(true, Ordering::Relaxed);
    }

    fn on_playback_control_request(
        &self,
        request: PlaybackControlRequest,
    ) -> Option<PlaybackState> {
        let player = self.player.as_ref()?;
        let state = playback::lock(player).control(&request, Instant::now());
        tracing::debug!(?request, ?state, "playback control");
        Some(state)
    }
}

/// What a [`ViewServer`] offers beyond its channels.
#[derive(Default)]
pub struct Offers {
    /// Playback control of a recording, by this player.
    pub player: Option<SharedPlayer>,
    /// The `Parameters` capability, answered by this handler.
    pub parameters: Option<Arc<dyn ParameterHandler>>,
}

/// A Foxglove WebSocket server with the [`Drawer`]'s channels, in a context of its own.
pub struct ViewServer {
    handle: Option<WebSocketServerHandle>,
    context: Arc<Context>,
    channels: HashMap<String, Arc<RawChannel>>,
    listener: Arc<Listener>,
}

impl ViewServer {
    /// Serves on `host:port` (port 0: a free one) and advertises `channels` at once.
    pub fn start(host: &str, port: u16, channels: &[ViewChannel]) -> Result<Self, ViewError> {
        Self::start_offering(host, port, channels, Offers::default())
    }

    /// As [`ViewServer::start`], for playing a recording back: advertises `PlaybackControl`
    /// (with the player's time range as the data's start and end) and the server's `Time`,
    /// and hands the clients' playback requests to `player`.
    pub fn start_playback(
        host: &str,
        port: u16,
        channels: &[ViewChannel],
        player: SharedPlayer,
    ) -> Result<Self, ViewError> {
        let offers = Offers {
            player: Some(player),
            ..Offers::default()
        };
        Self::start_offering(host, port, channels, offers)
    }

    /// As [`ViewServer::start`], with what `offers` adds.
    pub fn start_offering(
        host: &str,
        port: u16,
        channels: &[ViewChannel],
        offers: Offers,
    ) -> Result<Self, ViewError> {
        let Offers { player, parameters } = offers;
        let context = Context::new();
        let range = player.as_ref().map(|p| playback::lock(p).range());
        let listener = Arc::new(Listener {
            player,
            ..Listener::default()
        });
        let mut builder = WebSocketServer::new()
            .name("lida")
            .bind(host, port)
            .context(&context)
            .listener(listener.clone());
        if let Some((start, end)) = range {
            builder = builder
                .capabilities([Capability::PlaybackControl, Capability::Time])
                .playback_time_range(start, end);
        }
        if let Some(parameters) = parameters {
            builder = builder.parameter_handler(parameters);
        }
        let handle = builder.start_blocking().map_err(|e| ViewError::Serve {
            host: host.to_owned(),
            port,
            reason: e.to_string(),
        })?;
        let mut server = Self {
            handle: Some(handle),
            context,
            channels: HashMap::new(),
            listener,
        };
        for channel in channels {
            server.channel(channel)?;
        }
        Ok(server)
    }

    /// The port it serves on.
    pub fn port(&self) -> u16 {
        self.handle.as_ref().map_or(0, WebSocketServerHandle::port)
    }

    /// Clients connected now.
    pub fn clients(&self) -> usize {
        self.handle
            .as_ref()
            .map_or(0, WebSocketServerHandle::client_count)
    }

    fn channel(&mut self, channel: &ViewChannel) -> Result<&Arc<RawChannel>, ViewError> {
        if !self.channels.contains_key(&channel.topic) {
            let raw = ChannelBuilder::new(&channel.topic)
                .message_encoding(channel.message_encoding)
                .schema(channel.schema.clone())
                .context(&self.context)
                .build_raw()
                .map_err(|e| ViewError::Channel {
                    topic: channel.topic.clone(),
                    reason: e.to_string(),
                })?;
            self.channels.insert(channel.topic.clone(), raw);
        }
        Ok(&self.channels[&channel.topic])
    }

    /// Sends one message on `channel` to the clients subscribed to it.
    pub fn log(&mut self, channel: &ViewChannel, bytes: &[u8]) {
        match self.channel(channel) {
            Ok(raw) => raw.log(bytes),
            Err(e) => tracing::warn!("{e}"),
        }
    }

    /// Sends one message on `channel` with log time `log_time` (ns), as a recording holds it.
    pub fn log_at(&mut self, channel: &ViewChannel, log_time: u64, bytes: &[u8]) {
        let meta = PartialMetadata {
            log_time: Some(log_time),
        };
        match self.channel(channel) {
            Ok(raw) => raw.log_with_meta(bytes, meta),
            Err(e) => tracing::warn!("{e}"),
        }
    }

    /// Says the playback's `state` to every client.
    pub fn broadcast_state(&self, state: PlaybackState) {
        if let Some(handle) = &self.handle {
            handle.broadcast_playback_state(state);
        }
    }

    /// Says the server's time (ns of log time) to every client.
    pub fn broadcast_time(&self, time: u64) {
        if let Some(handle) = &self.handle {
            handle.broadcast_time(time);
        }
    }

    /// Whether a client has connected since the last call.
    pub fn take_new_client(&self) -> bool {
        self.listener.connected.swap(false, Ordering::Relaxed)
    }

    /// Waits until a client has subscribed and [`SETTLE`] has passed without another
    /// subscription, or until `give_up` says so.
    pub fn wait_for_subscriber(&self, give_up: &dyn Fn() -> bool) {
        while !self.settled() && !give_up() {
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Whether a client has subscribed and [`SETTLE`] has passed since the last
    /// subscription.
    pub fn settled(&self) -> bool {
        let last = self.listener.last.lock().ok().and_then(|l| *l);
        last.is_some_and(|l| l.elapsed() >= SETTLE)
    }

    /// Lets the clients read what is queued for up to [`LINGER`], then stops the server.
    pub fn finish(mut self) {
        let start = Instant::now();
        while self.clients() > 0 && start.elapsed() < LINGER {
            std::thread::sleep(Duration::from_millis(20));
        }
        // The server's tasks end in the background: a client that never closes its end
        // cannot hold the process.
        if let Some(handle) = self.handle.take() {
            handle.stop().detach_all();
        }
    }
}

/// What the viewer's thread draws.
pub enum Feed {
    /// Every message of an in-process cycle.
    Cycle(Arc<CycleMessages>),
    /// A message of the bus, drawn as `Input`.
    Bus(Input, Vec<u8>),
    /// A trial end's JSON at its virtual time.
    TrialEnd(u64, Vec<u8>),
}

/// The viewer's thread: a [`Drawer`] and a [`ViewServer`] fed through a bounded queue.
pub struct ViewFeed {
    sender: Option<mpsc::SyncSender<Feed>>,
    /// Set by [`ViewFeed::finish`]: the thread draws what is queued and stops.
    closing: Arc<AtomicBool>,
    dropped: Arc<AtomicU64>,
    port: u16,
    thread: Option<JoinHandle<()>>,
    /// The stamp of the last cycle seen (for the trial end of an in-process run).
    last_stamp: lida_core::Stamp,
}

impl ViewFeed {
    /// Starts `server` drawing with `drawer` on a thread of its own.
    pub fn start(server: ViewServer, mut drawer: Drawer) -> Result<Self, ViewError> {
        let (sender, receiver) = mpsc::sync_channel::<Feed>(QUEUE);
        let port = server.port();
        let closing = Arc::new(AtomicBool::new(false));
        let done = closing.clone();
        let thread = std::thread::Builder::new()
            .name("foxglove-view".into())
            .spawn(move || {
                let mut server = server;
                let mut emit = |channel: &ViewChannel, _t: u64, bytes: &[u8]| {
                    server.log(channel, bytes);
                };
                // Until closed: by its owner (a bus subscription may still hold a sender), or
                // when every sender is gone.
                loop {
                    let item = match receiver.recv_timeout(Duration::from_millis(50)) {
                        Ok(item) => item,
                        Err(mpsc::RecvTimeoutError::Timeout) if !done.load(Ordering::Relaxed) => {
                            continue;
                        }
                        Err(_) => match receiver.try_recv() {
                            Ok(item) => item,
                            Err(_) => break,
                        },
                    };
                    match item {
                        Feed::Cycle(messages) => {
                            let stamp = messages.stamp();
                            if let Some(frame) = messages.frame() {
                                drawer.frame(stamp, frame, &mut emit);
                            }
                            if let Some(sms) = messages.motor() {
                                drawer.sms(stamp, sms, &mut emit);
                            }
                        }
                        Feed::Bus(input, json) => drawer.message(input, &json, &mut emit),
                        Feed::TrialEnd(t, json) => drawer.trial_end(t, &json, &mut emit),
                    }
                }
                server.finish();
            })?;
        Ok(Self {
            sender: Some(sender),
            closing,
            dropped: Arc::new(AtomicU64::new(0)),
            port,
            thread: Some(thread),
            last_stamp: lida_core::Stamp::default(),
        })
    }

    /// The server's port.
    pub fn port(&self) -> u16 {
        self.port
    }

    /// A sender for other threads (a bus subscription's callback): as [`ViewFeed::send`].
    pub fn sender(&self) -> Option<FeedSender> {
        Some(FeedSender {
            sender: self.sender.clone()?,
            dropped: self.dropped.clone(),
        })
    }

    /// Hands `item` to the viewer's thread, or drops it if its queue is full: never waits.
    pub fn send(&self, item: Feed) {
        if let Some(sender) = &self.sender
            && sender.try_send(item).is_err()
        {
            self.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// Messages dropped so far because the viewer's thread was behind.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }

    /// Closes the queue, lets the thread draw what is in it and the clients read it (see
    /// [`ViewServer::finish`]), and returns how many messages were dropped.
    pub fn finish(mut self) -> u64 {
        self.close();
        self.dropped()
    }

    fn close(&mut self) {
        self.sender = None;
        self.closing.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

impl Drop for ViewFeed {
    fn drop(&mut self) {
        self.close();
    }
}

/// A clonable handle on a [`ViewFeed`]'s queue.
#[derive(Clone)]
pub struct FeedSender {
    sender: mpsc::SyncSender<Feed>,
    dropped: Arc<AtomicU64>,
}

impl FeedSender {
    /// As [`ViewFeed::send`].
    pub fn send(&self, item: Feed) {
        if self.sender.try_send(item).is_err() {
            self.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }
}

impl Observer for ViewFeed {
    fn wants_messages(&self) -> bool {
        true
    }

    fn on_messages(&mut self, messages: &Arc<CycleMessages>) {
        self.last_stamp.clone_from(&messages.stamp);
        self.send(Feed::Cycle(messages.clone()));
    }

    fn on_trial_end(&mut self, trial: &TrialReport) {
        let json = crate::recorder::trial_end_json(&self.last_stamp, &trial.metrics);
        self.send(Feed::TrialEnd(self.last_stamp.virtual_ns, json));
    }
}
