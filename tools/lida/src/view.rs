//! `lida view` and the `--view` of `lida run`, `lida launch` and `lida replay`: a run served
//! live to Foxglove by the Foxglove SDK's WebSocket server (`lida_record::serve`), drawn by
//! the same mapping as the recordings' Foxglove channels (`lida_record::Drawer`).
//!
//! `lida view --run-id R` joins a live run as an observer from any host: it only subscribes
//! (so it works with the read-only `viewer` login of examples/zenoh/viewer-client.json5),
//! and hands what it hears to the server's thread without ever blocking the subscription.
//! Its Foxglove Parameters panel shows and changes the instances' live parameters
//! (`view_params.rs`, as `lida param` does); a read-only login can only read them.

use crate::shm_sources::{ShmFrames, ShmPorts};
use anyhow::{Context, Result, anyhow};
use clap::Args;
use lida_graph::ports;
use lida_record::serve::{Feed, ViewFeed, ViewServer};
use lida_record::view::{Input, drawn};
use lida_record::{Drawer, Route, Routes};
use lida_record::{FrameSource, LiveFrame, PortSource};
use lida_transport::{SessionOptions, keys};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use zenoh::Wait;

pub use crate::watch::ServeArgs;

/// Starts the server for `drawer`'s channels, prints where it listens, waits for a client if
/// asked (until `give_up`), and starts its thread.
pub fn serve(args: &ServeArgs, drawer: Drawer, give_up: &dyn Fn() -> bool) -> Result<ViewFeed> {
    serve_offering(args, drawer, give_up, lida_record::Offers::default())
}

/// As [`serve`], the server offering `offers` too.
fn serve_offering(
    args: &ServeArgs,
    drawer: Drawer,
    give_up: &dyn Fn() -> bool,
    offers: lida_record::Offers,
) -> Result<ViewFeed> {
    let server = ViewServer::start_offering(&args.view_host, args.port, drawer.channels(), offers)?;
    eprintln!("foxglove: ws://{}:{}", args.view_host, server.port());
    if args.view_wait {
        eprintln!("waiting for a Foxglove client to subscribe (--view-wait)");
        server.wait_for_subscriber(give_up);
    }
    Ok(ViewFeed::start(server, drawer)?)
}

/// Finishes a viewer, if there is one: what is queued is sent, the clients get a moment to
/// read it.
pub fn finish(feed: Option<ViewFeed>) {
    let Some(feed) = feed else {
        return;
    };
    let dropped = feed.finish();
    if dropped > 0 {
        eprintln!("the viewer was behind: {dropped} messages were not shown");
    }
}

/// `lida view`.
#[derive(Args, Debug)]
pub struct ViewArgs {
    /// The run to watch.
    #[arg(long)]
    run_id: String,
    /// Zenoh endpoint of the run's router.
    #[arg(long, default_value = lida_node::launcher::DEFAULT_ENDPOINT)]
    connect: Vec<String>,
    /// A Zenoh JSON5 config (credentials, TLS): the viewer then joins as a client of the
    /// router; the read-only `viewer` login is enough.
    #[arg(long)]
    zenoh_config: Option<PathBuf>,
    /// The run's agent config: its FSMs name the channels (built in as for `lida run`).
    #[arg(long, default_value_os_t = crate::defaults::condition("dynamic"))]
    agent: PathBuf,
    /// The run's world config: its arena is drawn.
    #[arg(long, default_value_os_t = crate::defaults::world())]
    world: PathBuf,
    /// The run's component graph (default: the paper's, built in).
    #[arg(long)]
    graph: Option<PathBuf>,
    #[command(flatten)]
    serve: ServeArgs,
    /// Declare a liveliness token once subscribed (`lida launch --view` waits for it before
    /// starting the run). Needs a login that may declare tokens.
    #[arg(long, hide = true)]
    announce: bool,
    /// Read the cycle frames from the run's iceoryx2 shared memory instead of Zenoh (the
    /// environment runs on this host with frames over shared memory; `lida launch --view`
    /// says so), polled on a timer like the recorder's.
    #[arg(long)]
    shm_frames: bool,
    /// Ports to read from the run's iceoryx2 shared memory instead of Zenoh, comma-separated
    /// `component/port` (`lida launch --view` passes the SMS's output where it travels
    /// there). Polled on a timer: the run's nodes send the viewer nothing over Zenoh and never
    /// wake it, so watching takes no CPU time from their pollers.
    #[arg(long, value_delimiter = ',')]
    shm_ports: Vec<String>,
}

/// What `lida view` reads from shared memory (`--shm-frames`, `--shm-ports`).
struct ShmSources {
    frames: Option<ShmFrames>,
    ports: Option<(ShmPorts, Vec<Option<Input>>)>,
}

impl ShmSources {
    fn open(args: &ViewArgs, routes: &Routes) -> Result<Option<Self>> {
        if !args.shm_frames && args.shm_ports.is_empty() {
            return Ok(None);
        }
        let run = lida_core::RunId::new(args.run_id.clone());
        let frames = match args.shm_frames {
            true => Some(ShmFrames::new(
                lida_transport::frames::FrameSubscriber::open_polling(&args.run_id)
                    .map_err(|e| anyhow!("frames over iceoryx2: {e}"))?,
                run,
            )),
            false => None,
        };
        let mut names = Vec::new();
        let mut inputs = Vec::new();
        for name in &args.shm_ports {
            let (component, port) = name
                .split_once('/')
                .ok_or_else(|| anyhow!("--shm-ports: `{name}` is not component/port"))?;
            names.push((component, port));
            inputs.push(drawn(routes, routes.route(&routes.key(component, port))));
        }
        let ports = match names.is_empty() {
            true => None,
            false => Some((
                ShmPorts(
                    lida_transport::ports::ShmInbox::open_polling(&args.run_id, &names)
                        .map_err(|e| anyhow!("ports over iceoryx2: {e}"))?,
                ),
                inputs,
            )),
        };
        Ok(Some(Self { frames, ports }))
    }

    /// Hands what waits to `sender` (the cycle frames and drawn ports; substeps are drained
    /// and dropped); whether anything came.
    fn drain(&mut self, sender: &lida_record::FeedSender) -> Result<bool> {
        let mut any = false;
        if let Some(frames) = &mut self.frames {
            while let Some(frame) = frames.try_next()? {
                any = true;
                if let LiveFrame::Cycle(_, json) = frame {
                    sender.send(Feed::Bus(Input::Frame, json));
                }
            }
        }
        if let Some((ports, inputs)) = &mut self.ports {
            let n = ports.drain(&mut |index, payload| {
                if let Some(Some(input)) = inputs.get(index) {
                    sender.send(Feed::Bus(*input, payload.to_vec()));
                }
            })?;
            any |= n > 0;
        }
        Ok(any)
    }
}

/// Runs `lida view` until Ctrl-C, or until the run's report and a quiet moment after it.
pub fn view(args: ViewArgs) -> Result<()> {
    keys::check_run_id(&args.run_id)?;
    let configs = crate::defaults::Configs::default();
    let (agent, world) = configs.load_pair(&args.agent, &args.world)?;
    let graph = Arc::new(lida_config::graph_or_default(args.graph.as_deref())?.config);
    let routes = Routes::new(&args.run_id, graph);
    let mut options = match args.zenoh_config {
        Some(_) => SessionOptions::client(args.connect.clone()),
        None => SessionOptions::peer(args.connect.clone()),
    };
    options.config_file.clone_from(&args.zenoh_config);
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed))
        .context("installing the Ctrl-C handler")?;
    let drawer = Drawer::new(Some(world.config), agent.config.sms.priority.clone());
    let session = lida_transport::open(&options)
        .with_context(|| format!("connecting to {:?}", args.connect))?;
    // The Parameters panel: every instance's live parameters (`lida param`).
    let parameters = crate::view_params::BusParameters::new(&session, &args.run_id, routes.graph());
    let offers = lida_record::Offers {
        parameters: Some(Arc::new(crate::view_params::Handler(Arc::new(parameters)))),
        ..lida_record::Offers::default()
    };
    let feed = serve_offering(
        &args.serve,
        drawer,
        &|| stop.load(Ordering::Relaxed),
        offers,
    )?;
    let watch = Watch::default();
    let sender = feed
        .sender()
        .ok_or_else(|| anyhow!("the viewer has stopped"))?;
    let mut shm = ShmSources::open(&args, &routes)?;
    let on_shm = ShmKeys {
        frames: args.shm_frames,
        ports: args.shm_ports.clone(),
    };
    let subscribers = subscribe(&session, Arc::new(routes), sender.clone(), &watch, &on_shm)?;
    let _token = match args.announce {
        true => Some(
            session
                .liveliness()
                .declare_token(keys::alive(&args.run_id, lida_node::launcher::VIEWER))
                .wait()
                .map_err(|e| anyhow!("viewer's token: {e}"))?,
        ),
        false => None,
    };
    eprintln!("viewing run {} (Ctrl-C to stop)", args.run_id);
    while !stop.load(Ordering::Relaxed) {
        if let Some(shm) = &mut shm
            && shm.drain(&sender)?
            && let Ok(mut t) = watch.last.lock()
        {
            *t = Instant::now();
        }
        let quiet = watch.last.lock().map_or(Duration::ZERO, |t| t.elapsed());
        if watch.reported.load(Ordering::Relaxed) && quiet >= lida_record::QUIET_AFTER_REPORT {
            break;
        }
        std::thread::sleep(match shm {
            Some(_) => lida_record::DRAIN_PERIOD,
            None => Duration::from_millis(20),
        });
    }
    drop(subscribers);
    finish(Some(feed));
    Ok(())
}

/// What `lida view` reads from shared memory rather than subscribe to.
struct ShmKeys {
    frames: bool,
    /// `component/port`.
    ports: Vec<String>,
}

/// What the viewer's subscriptions tell its main loop: the report came, and when anything
/// last did.
#[derive(Clone)]
struct Watch {
    reported: Arc<AtomicBool>,
    last: Arc<std::sync::Mutex<Instant>>,
}

impl Default for Watch {
    fn default() -> Self {
        Self {
            reported: Arc::default(),
            last: Arc::new(std::sync::Mutex::new(Instant::now())),
        }
    }
}

/// Subscribes to what is drawn (the environment's frames and trial ends, the SMS's output)
/// and to the report that ends the run, not to the high-rate substeps: each sample goes to
/// `sender`, which never waits.
fn subscribe(
    session: &zenoh::Session,
    routes: Arc<Routes>,
    sender: lida_record::FeedSender,
    watch: &Watch,
    on_shm: &ShmKeys,
) -> Result<Vec<zenoh::pubsub::Subscriber<()>>> {
    let sms = routes.graph().learner_name();
    let frame = (!on_shm.frames).then(|| routes.environment_key(&ports::ENVIRONMENT_FRAME));
    let output = [sms, ports::SMS_OUTPUT.name].join("/");
    let output = (!on_shm.ports.contains(&output)).then(|| routes.key(sms, ports::SMS_OUTPUT.name));
    let keys: Vec<String> = [
        frame,
        Some(routes.environment_key(&ports::ENVIRONMENT_TRIAL)),
        Some(routes.environment_key(&ports::ENVIRONMENT_REPORT)),
        output,
    ]
    .into_iter()
    .flatten()
    .collect();
    let on_sample = {
        let watch = watch.clone();
        Arc::new(move |key: &str, payload: Vec<u8>| {
            let route = routes.route(key);
            if let Ok(mut t) = watch.last.lock() {
                *t = Instant::now();
            }
            match (route, drawn(&routes, route)) {
                (Route::Report, _) => watch.reported.store(true, Ordering::Relaxed),
                (_, Some(input)) => sender.send(Feed::Bus(input, payload)),
                _ => {}
            }
        })
    };
    keys.iter()
        .map(|key| {
            let on_sample = on_sample.clone();
            session
                .declare_subscriber(key)
                .callback(move |sample| {
                    on_sample(
                        sample.key_expr().as_str(),
                        sample.payload().to_bytes().into_owned(),
                    )
                })
                .wait()
                .map_err(|e| anyhow!("subscribe {key}: {e}"))
        })
        .collect()
}

/// `lida replay F.mcap --view`: the recording's Foxglove channels (`/lida/..`, drawn when it
/// was recorded) served to Foxglove with playback control (play, pause, seek, speed from the
/// app) on the recording's virtual time. It starts playing at `speed` (0: as fast as it
/// goes) unless a client has taken control first; at the end it stops, or, once a client has
/// controlled it, when no client has been connected for a moment (Ctrl-C stops it too).
pub fn replay(file: &std::path::Path, speed: f64, serve_args: &ServeArgs) -> Result<()> {
    use lida_record::playback::{self, Player};
    let bytes = std::fs::read(file).with_context(|| format!("reading {}", file.display()))?;
    let (channels, messages) = recorded_view(&bytes, file)?;
    let Some(player) = Player::new(messages, Instant::now()) else {
        anyhow::bail!(
            "{}: no Foxglove channels (/lida/..) to show: it was recorded without them",
            file.display()
        );
    };
    let player = Arc::new(std::sync::Mutex::new(player));
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed))
        .context("installing the Ctrl-C handler")?;
    let stopped = || stop.load(Ordering::Relaxed);
    let mut server = ViewServer::start_playback(
        &serve_args.view_host,
        serve_args.port,
        &channels,
        player.clone(),
    )?;
    eprintln!("foxglove: ws://{}:{}", serve_args.view_host, server.port());
    if serve_args.view_wait {
        eprintln!("waiting for a Foxglove client to subscribe (--view-wait)");
    }
    // Served from now on: a client that takes control while the replay waits is played to
    // at once.
    let auto = playback::AutoStart {
        speed,
        wait: serve_args.view_wait,
    };
    let shown = playback::play(&mut server, &player, &channels, auto, &stopped);
    eprintln!("showed {shown} messages");
    server.finish();
    Ok(())
}

/// The drawn channels of a recording (`/lida/..`) and their messages.
fn recorded_view(
    bytes: &[u8],
    file: &std::path::Path,
) -> Result<(
    Vec<lida_record::ViewChannel>,
    Vec<lida_record::playback::Recorded>,
)> {
    let mut channels: Vec<lida_record::ViewChannel> = Vec::new();
    // The served channel of each recorded one, if it is drawn.
    let mut served = std::collections::HashMap::<u16, Option<usize>>::new();
    let mut messages = Vec::new();
    for message in
        mcap::MessageStream::new(bytes).map_err(|e| anyhow!("{}: {e}", file.display()))?
    {
        let m = message.map_err(|e| anyhow!("{}: {e}", file.display()))?;
        let index = *served.entry(m.channel.id).or_insert_with(|| {
            let channel = view_channel(&m.channel)?;
            Some(
                match channels.iter().position(|c| c.topic == channel.topic) {
                    Some(i) => i,
                    None => {
                        channels.push(channel);
                        channels.len() - 1
                    }
                },
            )
        });
        let Some(index) = index else {
            continue;
        };
        messages.push(lida_record::playback::Recorded {
            channel: index,
            log_time: m.log_time,
            data: m.data.into_owned(),
        });
    }
    Ok((channels, messages))
}

/// The Foxglove channel a recorded channel is, if it is one of the drawn ones.
fn view_channel(channel: &mcap::Channel<'_>) -> Option<lida_record::ViewChannel> {
    let schema = channel.schema.as_ref()?;
    lida_record::ViewChannel::recorded(
        &channel.topic,
        &channel.message_encoding,
        (&schema.name, &schema.encoding, &schema.data),
    )
}
