//! What `lida run` keeps beside the run: the MCAP recorder (`--record`), the Foxglove viewer
//! (`--view`), and for a graph with external components the launch around them. All three
//! need the bus (the `bus` feature, on by default); a lida built without it
//! (`--no-default-features`, the README's quick first build) says so when one is asked for.

use crate::run::RunArgs;
use anyhow::Result;
use clap::Args;
use lida_config::Loaded;
use lida_core::config::{AgentConfig, WorldConfig};
use lida_graph::Graph;
use lida_runtime::Protocol;

#[cfg(feature = "bus")]
use lida_record::serve::DEFAULT_PORT;
/// The Foxglove server's default port (Foxglove's own default; `lida_record::serve`'s).
#[cfg(not(feature = "bus"))]
const DEFAULT_PORT: u16 = 8765;

/// Where and how the Foxglove server serves (`lida view`, and `--view` elsewhere).
#[derive(Args, Clone, Debug)]
pub struct ServeArgs {
    /// The Foxglove WebSocket server's port (0: a free one). The server prints
    /// `foxglove: ws://HOST:PORT` on stderr once it listens.
    #[arg(long, default_value_t = DEFAULT_PORT)]
    pub port: u16,
    /// The address the Foxglove server binds (0.0.0.0: reachable from other machines).
    #[arg(long, default_value = "127.0.0.1")]
    pub view_host: String,
    /// Before the first step, wait for a Foxglove client to subscribe (and 0.5 s more for the
    /// rest of its subscriptions), so that it sees the run from its start.
    #[arg(long)]
    pub view_wait: bool,
}

impl ServeArgs {
    /// The arguments that give these settings to a `lida view` child.
    #[cfg(feature = "bus")]
    pub fn to_args(&self) -> Vec<String> {
        let mut args = vec![
            "--port".to_owned(),
            self.port.to_string(),
            "--view-host".to_owned(),
            self.view_host.clone(),
        ];
        if self.view_wait {
            args.push("--view-wait".to_owned());
        }
        args
    }
}

#[cfg(feature = "bus")]
pub use lida_record::{BackgroundRecorder as Recorder, ViewFeed as Viewer};

/// No recorder in a build without the bus: `--record` is refused before the run.
#[cfg(not(feature = "bus"))]
pub enum Recorder {}
/// No viewer in a build without the bus: `--view` is refused before the run.
#[cfg(not(feature = "bus"))]
pub enum Viewer {}
#[cfg(not(feature = "bus"))]
impl lida_runtime::Observer for Recorder {}
#[cfg(not(feature = "bus"))]
impl lida_runtime::Observer for Viewer {}

/// The error of a build without the bus, for the flag or feature that needs it.
#[cfg(not(feature = "bus"))]
pub fn needs_bus(what: &str) -> anyhow::Error {
    anyhow::anyhow!(
        "{what} needs the bus, and this lida was built without it (--no-default-features): \
         build the whole of it with `cargo build --release -p lida`"
    )
}

/// The recorder of `--record`, if asked for.
pub fn recorder(
    args: &RunArgs,
    protocol: &Protocol,
    agent: &Loaded<AgentConfig>,
    world: &Loaded<WorldConfig>,
    graph: &Graph,
) -> Result<Option<Recorder>> {
    let Some(path) = &args.record else {
        return Ok(None);
    };
    #[cfg(feature = "bus")]
    {
        let info = crate::record::run_info(protocol, agent, world, graph, "in-process");
        Ok(Some(Recorder::create(path, &info)?))
    }
    #[cfg(not(feature = "bus"))]
    {
        let _ = (path, protocol, agent, world, graph);
        Err(needs_bus("--record"))
    }
}

/// Finishes the recording, if there is one, and says how much it holds.
pub fn finish_recording(recorder: Option<Recorder>, args: &RunArgs) -> Result<()> {
    let Some(recorder) = recorder else {
        return Ok(());
    };
    #[cfg(feature = "bus")]
    {
        let n = recorder.finish()?;
        let path = args.record.as_deref().unwrap_or(std::path::Path::new("?"));
        eprintln!("recorded {n} messages to {}", path.display());
        Ok(())
    }
    #[cfg(not(feature = "bus"))]
    {
        let _ = args;
        match recorder {}
    }
}

/// The Foxglove viewer of `--view`, serving (and with `--view-wait`, subscribed to) before
/// the first step.
pub fn viewer(args: &RunArgs, agent: &AgentConfig, world: &WorldConfig) -> Result<Option<Viewer>> {
    if !args.view {
        return Ok(None);
    }
    #[cfg(feature = "bus")]
    {
        let drawer = lida_record::Drawer::new(Some(world.clone()), agent.sms.priority.clone());
        Ok(Some(crate::view::serve(&args.serve, drawer, &|| false)?))
    }
    #[cfg(not(feature = "bus"))]
    {
        let _ = (agent, world);
        Err(needs_bus("--view"))
    }
}

/// Finishes the viewer, if there is one.
pub fn finish_viewer(viewer: Option<Viewer>) {
    #[cfg(feature = "bus")]
    crate::view::finish(viewer);
    #[cfg(not(feature = "bus"))]
    if let Some(viewer) = viewer {
        match viewer {}
    }
}

/// Runs a graph with external components: the built-in ones here, as nodes around an
/// embedded router, the externals started and supervised as in `lida launch`.
pub fn run_with_externals(
    args: &RunArgs,
    configs: &crate::defaults::Configs,
    agent: &Loaded<AgentConfig>,
    world: &WorldConfig,
    graph: Loaded<Graph>,
) -> Result<()> {
    #[cfg(feature = "bus")]
    {
        crate::launch::run_in_process_with_externals(args, configs, agent, world, graph)
    }
    #[cfg(not(feature = "bus"))]
    {
        let _ = (args, configs, agent, world, graph);
        Err(needs_bus("a graph with external components"))
    }
}
