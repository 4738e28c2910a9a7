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
    /// action_selection, sms).
    components: String,
    /// The run's component graph (default: the paper's, built in).
    #[arg(long)]
    graph: Option<PathBuf>,
    /// Agent config (TOML).
    #[arg(long)]
    agent: PathBuf,
    /// World config (TOML).
    #[arg(long)]
    world: PathBuf,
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

/// Runs `lida node`.
pub fn run(args: NodeArgs) -> Result<()> {
    let graph = std::sync::Arc::new(lida_config::graph_or_default(args.graph.as_deref())?.config);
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
    let (agent, world) = lida_config::load_pair(&args.agent, &args.world)?;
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
    session.lease = Some(std::time::Duration::from_secs_f64(args.peer_timeout));
    let wiring = lida_node::wiring::Wiring {
        graph,
        frames: args.frames.into(),
        shm_peers,
        spin: std::time::Duration::from_micros(args.spin_us),
    };
    lida_node::process::run_process(
        &names,
        &args.run_id,
        &agent.config,
        &world.config,
        &session,
        &wiring,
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
            if builtins.contains(&name) {
                Ok(name.to_owned())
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
