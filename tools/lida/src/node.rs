//! `lida node`: one process of a distributed run, holding one or more components.

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use lida_node::frames::FramesMode;
use lida_node::launcher::DEFAULT_ENDPOINT;
use lida_transport::SessionOptions;
use std::path::PathBuf;

/// Arguments of `lida node`.
#[derive(Args, Debug)]
pub struct NodeArgs {
    /// Component(s) to run, comma-separated, by their names in the graph (the paper's:
    /// environment, sensory_memory, pam, csm, attention, global_workspace, procedural_memory,
    /// action_selection, sms); or one external component of the graph, whose command it then
    /// runs with the run in its environment (how `lida launch` places an external on another
    /// host).
    components: String,
    /// The run's component graph (default: the paper's, built in).
    #[arg(long)]
    graph: Option<PathBuf>,
    /// Agent config (TOML).
    #[arg(long, required_unless_present = "run_stdin")]
    agent: Option<PathBuf>,
    /// World config (TOML).
    #[arg(long, required_unless_present = "run_stdin")]
    world: Option<PathBuf>,
    /// Read the run (agent, world, graph, Zenoh config) from the first line of standard input
    /// instead of files, and exit when standard input ends: how `lida launch` starts a node on
    /// another host over ssh (the line is `lida_node::shipped::ShippedRun` as JSON).
    #[arg(long, conflicts_with_all = ["agent", "world", "graph", "zenoh_config"])]
    run_stdin: bool,
    /// The run to join.
    #[arg(long)]
    run_id: String,
    /// Zenoh endpoints to connect to (default: where `lida launch` listens by default).
    #[arg(long)]
    connect: Vec<String>,
    /// A Zenoh JSON5 config to start from.
    #[arg(long)]
    zenoh_config: Option<PathBuf>,
    /// How frames reach Sensory Memory.
    #[arg(long, value_enum, default_value_t = Frames::Zenoh)]
    frames: Frames,
    /// Zenoh role.
    #[arg(long, value_enum, default_value_t = Session::Peer)]
    session: Session,
    /// Components on this host in other processes, comma-separated: messages to and from them
    /// travel over iceoryx2 shared memory (and still on Zenoh for everyone else). `lida launch`
    /// passes the placement's choice.
    #[arg(long, value_delimiter = ',')]
    shm_peers: Vec<String>,
    /// How long, in µs, shared-memory inputs poll for the next message before sleeping (the
    /// placement's `spin_us`).
    #[arg(long, default_value_t = lida_transport::frames::DEFAULT_SPIN.as_micros() as u64, value_parser = clap::value_parser!(u64).range(..=lida_node::placement::MAX_SPIN_US))]
    spin_us: u64,
    /// Seconds the router may stay unreachable: the session's link lease (a shorter partition
    /// pauses the run and loses nothing). `lida launch` passes its `--peer-timeout`.
    #[arg(long, default_value_t = 30.0, value_parser = crate::launch::parse_seconds)]
    peer_timeout: f64,
    /// Serve this process's components' metrics in the Prometheus text format at
    /// http://ADDR/metrics (`HOST:PORT`; port 0 picks a free one, printed on standard error).
    #[arg(long, value_name = "ADDR")]
    metrics: Option<String>,
    /// Measure nothing and put no metrics on the bus (`lida bench`'s run without them).
    #[arg(long, hide = true, conflicts_with = "metrics")]
    no_metrics: bool,
}

/// `--frames`: the command line's names of [`FramesMode`].
#[derive(Clone, Copy, Debug, ValueEnum)]
enum Frames {
    /// iceoryx2 shared memory (environment and Sensory Memory on this host).
    Shm,
    /// Zenoh (any placement).
    Zenoh,
}

impl From<Frames> for FramesMode {
    fn from(frames: Frames) -> Self {
        match frames {
            Frames::Shm => Self::Shm,
            Frames::Zenoh => Self::Zenoh,
        }
    }
}

/// `--session`: the node's Zenoh role.
#[derive(Clone, Copy, Debug, ValueEnum)]
enum Session {
    /// Direct links between the nodes of one host.
    Peer,
    /// Everything through the router: for runs across hosts, where peers cannot reach each
    /// other's loopback links.
    Client,
}

/// Exit code of a node started with `--run-stdin` whose standard input ended: its ssh session
/// closed.
const SESSION_CLOSED: i32 = 4;

/// The run a node is given: from files, or shipped on standard input.
struct Given {
    graph: std::sync::Arc<lida_graph::Graph>,
    agent: lida_core::config::AgentConfig,
    world: lida_core::config::WorldConfig,
    zenoh_config: Option<String>,
}

impl Given {
    fn from_files(args: &NodeArgs) -> Result<Self> {
        let graph = lida_config::graph_or_default(args.graph.as_deref())?.config;
        let (Some(agent), Some(world)) = (&args.agent, &args.world) else {
            bail!("--agent and --world are needed without --run-stdin");
        };
        let (agent, world) = lida_config::load_pair(agent, world)?;
        Ok(Self {
            graph: std::sync::Arc::new(graph),
            agent: agent.config,
            world: world.config,
            zenoh_config: None,
        })
    }

    /// The run `shipped` on standard input; the rest of it is watched on a thread: its end
    /// (the ssh session closed) ends the process.
    fn from_shipped(shipped: lida_node::shipped::ShippedRun) -> Result<Self> {
        use std::io::Read;
        let graph = match &shipped.graph {
            Some(files) => {
                let dir = tempfile::tempdir().context("a folder for the shipped graph")?;
                files.load(dir.path())?
            }
            None => lida_config::default_graph().config,
        };
        std::thread::spawn(|| {
            let mut sink = [0u8; 256];
            while std::io::stdin().read(&mut sink).is_ok_and(|n| n > 0) {}
            tracing::error!("standard input ended (the ssh session closed): exiting");
            std::process::exit(SESSION_CLOSED);
        });
        Ok(Self {
            graph: std::sync::Arc::new(graph),
            agent: shipped.agent,
            world: shipped.world,
            zenoh_config: shipped.zenoh_config,
        })
    }
}

/// The first line of standard input, as the shipped run.
fn read_shipped() -> Result<lida_node::shipped::ShippedRun> {
    let mut line = String::new();
    std::io::stdin()
        .read_line(&mut line)
        .context("reading the run from standard input")?;
    Ok(lida_node::shipped::ShippedRun::from_line(&line)?)
}

/// Where an external component's run comes from.
enum ExternalRun<'a> {
    /// Standard input (started over ssh).
    Shipped(&'a lida_node::shipped::ShippedRun),
    /// Files at their paths here (started by hand).
    Files(&'a Given),
}

/// Runs an external component of the graph as its command, with the run in its environment
/// (`lida_node::external_node`), and exits as the command did.
fn run_external(args: &NodeArgs, from: ExternalRun) -> Result<()> {
    use lida_node::external_node::{self, Ended};
    let name = args.components.trim();
    let endpoint = args
        .connect
        .first()
        .map_or(DEFAULT_ENDPOINT, String::as_str);
    let context = || format!("external component {name}");
    let status = match from {
        ExternalRun::Shipped(shipped) => {
            match external_node::run_shipped(shipped, name, &args.run_id, endpoint)
                .with_context(context)?
            {
                Ended::Exited(status) => status,
                Ended::SessionClosed => std::process::exit(SESSION_CLOSED),
            }
        }
        ExternalRun::Files(given) => external_node::run_in_place(
            &given.graph,
            &given.agent,
            name,
            &args.run_id,
            endpoint,
            args.zenoh_config.as_deref(),
        )
        .with_context(context)?,
    };
    match status.code() {
        Some(0) => Ok(()),
        Some(code) => std::process::exit(code),
        None => bail!("external component {name}: {status}"),
    }
}

/// Runs `lida node`.
pub fn run(args: NodeArgs) -> Result<()> {
    let given = if args.run_stdin {
        let shipped = read_shipped()?;
        if shipped.external.is_some() {
            return run_external(&args, ExternalRun::Shipped(&shipped));
        }
        Given::from_shipped(shipped)?
    } else {
        let given = Given::from_files(&args)?;
        if lida_node::external_node::is_external(&given.graph, args.components.trim()) {
            return run_external(&args, ExternalRun::Files(&given));
        }
        given
    };
    let graph = given.graph;
    let names = components(&graph, args.components.split(','), "")?;
    let shm_peers = components(
        &graph,
        args.shm_peers.iter().map(String::as_str),
        "--shm-peers: ",
    )?;
    if !lida_transport::keys::valid_chunk(&args.run_id) {
        bail!(
            "run id `{}` must be non-empty, without / * $ ? # @ or spaces",
            args.run_id
        );
    }
    let connect = if args.connect.is_empty() {
        vec![DEFAULT_ENDPOINT.to_owned()]
    } else {
        args.connect
    };
    let mut session = match args.session {
        Session::Peer => SessionOptions::peer(connect),
        Session::Client => SessionOptions::client(connect),
    };
    session.config_file = args.zenoh_config;
    session.config_text = given.zenoh_config;
    session.lease = Some(std::time::Duration::from_secs_f64(args.peer_timeout));
    let wiring = lida_node::wiring::Wiring {
        graph,
        frames: args.frames.into(),
        shm_peers,
        spin: std::time::Duration::from_micros(args.spin_us),
    };
    lida_metrics::global().set_enabled(!args.no_metrics);
    let _served = match &args.metrics {
        Some(addr) => {
            let served = lida_metrics::http::MetricsServer::registry(
                addr,
                lida_metrics::global(),
                &args.run_id,
            )?;
            eprintln!("metrics: http://{}/metrics", served.addr());
            Some(served)
        }
        None => None,
    };
    lida_node::process::run_process(
        &names,
        &args.run_id,
        &given.agent,
        &given.world,
        &session,
        &wiring,
        lida_node::process::Launcher::Elsewhere,
    )
    .with_context(|| format!("node {}", args.components))
}

/// Names of built-in components of `graph`; an unknown name is an error naming it (after
/// `what`).
fn components<'a>(
    graph: &lida_graph::Graph,
    names: impl Iterator<Item = &'a str>,
    what: &str,
) -> Result<Vec<String>> {
    let builtins: Vec<&str> = graph
        .instances
        .iter()
        .filter(|i| i.kind().is_some())
        .map(|i| i.name.as_str())
        .collect();
    names
        .map(|name| {
            let name = name.trim();
            let external = graph
                .instances
                .iter()
                .any(|i| i.name == name && i.kind().is_none());
            if builtins.contains(&name) {
                Ok(name.to_owned())
            } else if external {
                Err(anyhow::anyhow!(
                    "{what}`{name}` is an external component: it runs alone, \
                     `lida node {name}` (the built-ins: {})",
                    builtins.join(", ")
                ))
            } else {
                Err(anyhow::anyhow!(
                    "{what}unknown component `{name}` (one of {})",
                    builtins.join(", ")
                ))
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_names_are_the_ones_the_launcher_passes() {
        for &frames in Frames::value_variants() {
            let name = frames.to_possible_value().unwrap();
            assert_eq!(FramesMode::from(frames).name(), name.get_name());
        }
    }
}
