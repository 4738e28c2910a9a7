//! `lida`: the command users run. Thin `main`: parse arguments, set up logs, call the command,
//! map errors to exit codes (2 for bad input such as a config error, 1 otherwise).

mod defaults;
mod experiment;
mod input;
mod policies;
mod report;
mod revision;
mod run;
mod state;
mod sweep;
mod trace;
mod watch;

// The bus: the distributed runtime, recording and viewing (feature `bus`, on by default).
#[cfg(feature = "bus")]
mod bench;
#[cfg(feature = "bus")]
mod dispatch;
#[cfg(feature = "bus")]
mod lab;
#[cfg(feature = "bus")]
mod launch;
#[cfg(feature = "bus")]
mod node;
#[cfg(feature = "bus")]
mod param;
#[cfg(feature = "bus")]
mod policy;
#[cfg(feature = "bus")]
mod priority;
#[cfg(feature = "bus")]
mod record;
#[cfg(feature = "bus")]
mod shm_sources;
#[cfg(feature = "bus")]
mod top;
#[cfg(feature = "bus")]
mod topic;
#[cfg(feature = "bus")]
mod view;
#[cfg(feature = "bus")]
mod view_params;
#[cfg(feature = "bus")]
mod worker;

use clap::{Parser, Subcommand};
use lida_config::ConfigError;
use std::io::IsTerminal;
use std::process::ExitCode;

/// The version and git revision of this build (`lida --version`): the launcher refuses a remote
/// `lida` whose `--version` says otherwise.
const VERSION: &str = concat!(
    env!("CARGO_PKG_VERSION"),
    " (",
    env!("LIDA_GIT_REVISION"),
    ")"
);

/// Sensorimotor learning in LIDA: a box-pushing robot that learns with a dynamic learning rate.
#[derive(Parser, Debug)]
#[command(name = "lida", version = VERSION, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run one agent in one world under the paper's protocol, in one process.
    Run(run::RunArgs),
    /// Run the paper's six conditions (or the given agents) over many seeds, in parallel, and
    /// write Table 1, Figure 5, runs.csv and summary.json.
    Experiment(experiment::ExperimentArgs),
    /// Run a sweep file's grid (agents × worlds × axis values × seeds) into
    /// DIR/results.sqlite, resuming where an earlier run of it stopped.
    Sweep(sweep::SweepArgs),
    #[cfg(feature = "bus")]
    /// Run the SMS's learning-rate policies on a canonical task (Herzfeld's z-switching, a
    /// drifting bandit, Sutton 1992's tracking): tuned on one set of seeds, reported on
    /// another, into DIR/results.sqlite (read by `lida report DIR`).
    Lab(lab::LabArgs),
    #[cfg(feature = "bus")]
    /// Serve sweep runs over Zenoh to `lida sweep FILE --connect E --workers`.
    Worker(worker::WorkerArgs),
    #[cfg(feature = "bus")]
    /// Start the whole graph as child processes over Zenoh (one per component by default),
    /// run the protocol in lockstep and stop every child cleanly.
    Launch(launch::LaunchArgs),
    #[cfg(feature = "bus")]
    /// Run one or more components (comma-separated) as this process, joined to a run.
    Node(node::NodeArgs),
    #[cfg(feature = "bus")]
    /// Look at the topics of live runs: list, echo, hz.
    Topic(topic::TopicArgs),
    #[cfg(feature = "bus")]
    /// A live run's components, one row each, refreshed every second: processing and input
    /// wait (p50, p99), late and dropped inputs, queue depth, CPU, RSS.
    Top(top::TopArgs),
    #[cfg(feature = "bus")]
    /// Print the running components, their liveliness and their wiring (text and Graphviz DOT).
    Graph(topic::GraphArgs),
    #[cfg(feature = "bus")]
    /// Measure the distributed runtime: Zenoh hop, iceoryx2 frame, lockstep cycle over
    /// processes, in-process cycle, their ratio, launch to first cycle.
    Bench(bench::BenchArgs),
    #[cfg(feature = "bus")]
    /// Record a live run (every key under lida/<run-id>/**) to an MCAP file.
    Record(record::RecordArgs),
    #[cfg(feature = "bus")]
    /// Serve a live run to Foxglove (WebSocket): the arena, the robot, its rays, per FSM the
    /// rewards, β, Q, n and s, the trial metrics and the learning-rate policy.
    View(view::ViewArgs),
    #[cfg(feature = "bus")]
    /// Channels, schemas, message counts, time range, gaps and configs of a recording.
    Inspect(record::InspectArgs),
    #[cfg(feature = "bus")]
    /// Verify a recording: recompute every motor command and reward update from the recorded
    /// configs and frames (`--verify`).
    Replay(record::ReplayArgs),
    /// List the learning-rate policies: rules, parameters, defaults, sources.
    Policies(policies::PoliciesArgs),
    #[cfg(feature = "bus")]
    /// Switch a live run's learning-rate policy (`lida policy set`).
    Policy(policy::PolicyArgs),
    #[cfg(feature = "bus")]
    /// Get or change any instance's parameters in a live run (`lida param set`), each change
    /// an event of its trace, report and recording.
    Param(param::ParamArgs),
    /// Statistics, tables and figures of a sweep's results.sqlite (report.md, report.json,
    /// figures/): rerun any time.
    Report(report::ReportArgs),
}

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| "warn,zenoh=error".into()),
        )
        .with_writer(std::io::stderr)
        .with_ansi(colour_logs())
        .init();
    quiet_on_closed_pipe();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(args) => run::run(args),
        Command::Experiment(args) => experiment::run(args),
        Command::Sweep(args) => sweep::run(args),
        #[cfg(feature = "bus")]
        Command::Lab(args) => lab::run(args),
        #[cfg(feature = "bus")]
        Command::Worker(args) => worker::run(args),
        #[cfg(feature = "bus")]
        Command::Launch(args) => launch::run(args),
        #[cfg(feature = "bus")]
        Command::Node(args) => node::run(args),
        #[cfg(feature = "bus")]
        Command::Topic(args) => topic::topic(args),
        #[cfg(feature = "bus")]
        Command::Top(args) => top::run(args),
        #[cfg(feature = "bus")]
        Command::Graph(args) => topic::graph(args),
        #[cfg(feature = "bus")]
        Command::Bench(args) => bench::run(args),
        #[cfg(feature = "bus")]
        Command::Record(args) => record::record(args),
        #[cfg(feature = "bus")]
        Command::Inspect(args) => record::inspect(args),
        #[cfg(feature = "bus")]
        Command::View(args) => view::view(args),
        #[cfg(feature = "bus")]
        Command::Replay(args) => record::replay(args),
        Command::Policies(args) => policies::run(args),
        #[cfg(feature = "bus")]
        Command::Policy(args) => policy::run(args),
        #[cfg(feature = "bus")]
        Command::Param(args) => param::run(args),
        Command::Report(args) => report::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => exit_code(&error),
    }
}

/// What a command's error says and exits with: 2 for bad input (a config, a placement this
/// machine cannot run, an unreadable input), 130 for an interrupted sweep, 0 for a reader that
/// went away, 1 otherwise; an error a node already said to its launcher is not said again.
fn exit_code(error: &anyhow::Error) -> ExitCode {
    // Agent, world and placement files: file:line:column, field, "did you mean".
    if let Some(config) = error.downcast_ref::<ConfigError>() {
        eprintln!("error: {config}");
        return ExitCode::from(2);
    }
    // A node's failure, already said to its launcher (which prints it): said once.
    #[cfg(feature = "bus")]
    if error
        .downcast_ref::<lida_node::node::NodeError>()
        .is_some_and(|e| matches!(e, lida_node::node::NodeError::Reported(_)))
    {
        return ExitCode::from(1);
    }
    // A recording or results folder that cannot be read or is of another format.
    if let Some(unreadable) = error.downcast_ref::<input::Unreadable>() {
        eprintln!("error: {unreadable}");
        return ExitCode::from(2);
    }
    // A placement this machine cannot run (`--node-cpus`).
    #[cfg(feature = "bus")]
    if error
        .downcast_ref::<lida_node::placement::PlacementError>()
        .is_some()
    {
        eprintln!("error: {}", describe(error));
        return ExitCode::from(2);
    }
    // A sweep stopped by Ctrl-C: what was written stays, a rerun resumes.
    if let Some(stopped) = error.downcast_ref::<sweep::Interrupted>() {
        eprintln!("{stopped}");
        return ExitCode::from(130);
    }
    // A reader that went away (`lida topic echo ... | head`) is not an error.
    if error.chain().any(|e| {
        e.downcast_ref::<std::io::Error>()
            .is_some_and(|e| e.kind() == std::io::ErrorKind::BrokenPipe)
    }) {
        return ExitCode::SUCCESS;
    }
    eprintln!("error: {}", describe(error));
    ExitCode::from(1)
}

/// A reader that went away (`lida inspect F | head`) ends the command quietly: `println!`
/// panics on a closed standard output ("failed printing to stdout: Broken pipe"), and that
/// panic becomes a plain exit 0 here; every other panic is reported as before.
fn quiet_on_closed_pipe() {
    let report = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let payload = info.payload();
        let text = payload
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| payload.downcast_ref::<&str>().copied())
            .unwrap_or_default();
        if text.starts_with("failed printing to stdout") && text.contains("Broken pipe") {
            std::process::exit(0);
        }
        report(info);
    }));
}

/// Logs are coloured only on a terminal (never in a pipe or a file), and not when `NO_COLOR`
/// is set to anything but the empty string (<https://no-color.org>).
fn colour_logs() -> bool {
    std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none_or(|v| v.is_empty())
}

/// An error and its causes, `: `-joined like anyhow's `{:#}`, but without a cause whose text
/// the message before it already holds (library errors name their source in their message).
fn describe(error: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in error.chain() {
        let part = cause.to_string();
        if text.is_empty() {
            text = part;
        } else if !text.contains(&part) {
            text.push_str(": ");
            text.push_str(&part);
        }
    }
    text
}

#[cfg(all(test, feature = "bus"))]
mod tests {
    use super::describe;

    #[test]
    fn a_cause_already_in_the_message_is_not_repeated() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "no such file");
        let inner = lida_record::RecordError::Create {
            path: "/x/f.mcap".into(),
            source: io,
        };
        let error = anyhow::Error::new(inner).context("run r1");
        assert_eq!(
            describe(&error),
            "run r1: cannot create /x/f.mcap: no such file"
        );
        let plain = anyhow::anyhow!("top").context("outer");
        assert_eq!(describe(&plain), "outer: top");
    }
}
