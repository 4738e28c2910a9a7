//! `lida topic` and `lida graph`: look at live runs from outside, as a Zenoh client of the
//! launcher's router. Components answer `lida/<run>/<component>/@describe` with their ports.

use anyhow::{Context, Result, anyhow};
use clap::{Args, Subcommand};
use lida_node::launcher::DEFAULT_ENDPOINT;
use lida_transport::{SessionOptions, keys};
use serde_json::Value;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;
use std::time::{Duration, Instant};
use zenoh::{Session, Wait};

/// Where to connect.
#[derive(Args, Debug, Clone)]
pub(crate) struct ConnectArgs {
    /// Zenoh endpoint of a launcher's router (default: where `lida launch` listens by default).
    #[arg(long, global = true, default_value = DEFAULT_ENDPOINT)]
    connect: Vec<String>,
    /// A Zenoh JSON5 config to start from: credentials (e.g. a copy of
    /// examples/zenoh/viewer-client.json5), TLS. docs/distributed.md.
    #[arg(long, global = true)]
    zenoh_config: Option<std::path::PathBuf>,
}

impl ConnectArgs {
    pub(crate) fn open(&self) -> Result<Session> {
        let mut options = SessionOptions::client(self.connect.clone());
        options.config_file.clone_from(&self.zenoh_config);
        let session = lida_transport::open(&options).with_context(|| {
            format!(
                "connecting to {:?} (is a `lida launch` running?)",
                self.connect
            )
        })?;
        Ok(session)
    }
}

/// `lida topic ...`
#[derive(Args, Debug)]
pub struct TopicArgs {
    #[command(subcommand)]
    command: TopicCommand,
    #[command(flatten)]
    connect: ConnectArgs,
}

#[derive(Subcommand, Debug)]
enum TopicCommand {
    /// List the data keys of every live run, with their message types.
    List,
    /// Print every message on KEY (a key expression) as a JSON line.
    Echo {
        /// Key expression, e.g. `lida/<run>/sms/output` or `lida/*/environment/frame`.
        key: String,
        /// Stop after this many messages.
        #[arg(long)]
        count: Option<u64>,
    },
    /// Print the message rate on KEY once a second.
    Hz {
        /// Key expression.
        key: String,
        /// Stop after this many seconds.
        #[arg(long)]
        seconds: Option<u64>,
    },
}

/// The `@describe` answers of every live component: (run, component) → description.
fn describe_all(session: &Session) -> Result<BTreeMap<(String, String), Value>> {
    let replies = session
        .get("lida/*/*/@describe")
        .timeout(Duration::from_secs(2))
        .wait()
        .map_err(|e| anyhow!("query lida/*/*/@describe: {e}"))?;
    let mut out = BTreeMap::new();
    while let Ok(reply) = replies.recv() {
        let Ok(sample) = reply.result() else { continue };
        let Some((run, component, _)) = keys::parse(sample.key_expr().as_str()) else {
            continue;
        };
        let (run, component) = (run.to_owned(), component.to_owned());
        let text = sample
            .payload()
            .try_to_string()
            .map(|s| s.into_owned())
            .unwrap_or_default();
        let value: Value = serde_json::from_str(&text).unwrap_or(Value::Null);
        out.insert((run, component), value);
    }
    Ok(out)
}

/// Runs `lida topic`.
pub fn topic(args: TopicArgs) -> Result<()> {
    let mut out = std::io::stdout().lock();
    let session = args.connect.open()?;
    match args.command {
        TopicCommand::List => {
            let all = describe_all(&session)?;
            if all.is_empty() {
                writeln!(out, "no live run at {:?}", args.connect.connect)?;
            }
            for ((_, _), d) in all {
                for o in d["outputs"].as_array().into_iter().flatten() {
                    writeln!(
                        out,
                        "{}  [{}]",
                        o["key"].as_str().unwrap_or("?"),
                        o["type"].as_str().unwrap_or("?")
                    )?;
                }
            }
        }
        TopicCommand::Echo { key, count } => {
            let subscriber = session
                .declare_subscriber(&key)
                .wait()
                .map_err(|e| anyhow!("subscribe {key}: {e}"))?;
            let mut seen = 0;
            while count.is_none_or(|c| seen < c) {
                let sample = subscriber.recv().map_err(|e| anyhow!("{e}"))?;
                let text = sample
                    .payload()
                    .try_to_string()
                    .map(|s| s.into_owned())
                    .unwrap_or_else(|_| "<binary>".into());
                writeln!(out, "{} {text}", sample.key_expr())?;
                seen += 1;
            }
        }
        TopicCommand::Hz { key, seconds } => {
            let subscriber = session
                .declare_subscriber(&key)
                .wait()
                .map_err(|e| anyhow!("subscribe {key}: {e}"))?;
            let start = Instant::now();
            let (mut window, mut count) = (Instant::now(), 0u64);
            while seconds.is_none_or(|s| start.elapsed() < Duration::from_secs(s)) {
                if let Ok(Some(_)) = subscriber.recv_timeout(Duration::from_millis(100)) {
                    count += 1;
                }
                if window.elapsed() >= Duration::from_secs(1) {
                    writeln!(
                        out,
                        "{key}: {:.1} Hz",
                        count as f64 / window.elapsed().as_secs_f64()
                    )?;
                    (window, count) = (Instant::now(), 0);
                }
            }
        }
    }
    Ok(())
}

/// `lida graph`.
#[derive(Args, Debug)]
pub struct GraphArgs {
    #[command(flatten)]
    connect: ConnectArgs,
    /// Print only the Graphviz DOT.
    #[arg(long)]
    dot: bool,
    /// Print this graph file as declared (checked, no run needed) instead of the live runs.
    #[arg(long, conflicts_with = "schema")]
    graph: Option<std::path::PathBuf>,
    /// Print the JSON Schema of a built-in message type (e.g. `Coalition`,
    /// `Situation`): what an external component's schema file holds.
    #[arg(long)]
    schema: Option<String>,
    /// Write the JSON Schema of every built-in message type into this folder, one
    /// `<type>.json` each (snake case), as `lida-python-messages --lida` reads them.
    #[arg(long, conflicts_with_all = ["schema", "graph"])]
    schemas: Option<std::path::PathBuf>,
}

/// Runs `lida graph`: components with their liveliness, and the wiring, as text and DOT; or
/// a declared graph; or a message type's schema.
pub fn graph(args: GraphArgs) -> Result<()> {
    let mut out = std::io::stdout().lock();
    if let Some(name) = &args.schema {
        return write_schema(&mut out, name);
    }
    if let Some(dir) = &args.schemas {
        return write_schemas(dir);
    }
    if let Some(file) = &args.graph {
        return write_declared(&mut out, file, args.dot);
    }
    write_live(&mut out, &args)
}

/// `lida graph --schema NAME`: the JSON Schema of the built-in message type `name`.
fn write_schema(out: &mut impl Write, name: &str) -> Result<()> {
    let known = || {
        let names: Vec<&str> = lida_graph::MessageType::ALL
            .iter()
            .map(|t| t.name())
            .collect();
        names.join(", ")
    };
    let schema = lida_graph::MessageType::from_name(name)
        .ok_or_else(|| {
            anyhow!(
                "--schema `{name}`: no such message type (one of {})",
                known()
            )
        })?
        .schema()
        .ok_or_else(|| anyhow!("--schema `{name}`: this type has no generated schema"))?;
    writeln!(out, "{}", serde_json::to_string_pretty(&schema)?)?;
    Ok(())
}

/// `lida graph --schemas DIR`: every type's schema, as `DIR/<snake_case type>.json`.
fn write_schemas(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    for message in lida_graph::MessageType::ALL {
        let Some(schema) = message.schema() else {
            continue;
        };
        let mut file = String::new();
        for (i, c) in message.name().chars().enumerate() {
            if c.is_ascii_uppercase() && i > 0 {
                file.push('_');
            }
            file.push(c.to_ascii_lowercase());
        }
        let path = dir.join(format!("{file}.json"));
        let text = serde_json::to_string_pretty(&schema)? + "\n";
        std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

/// `lida graph --graph FILE`: the graph as declared, described and then as DOT (only the DOT
/// with `dot_only`).
fn write_declared(out: &mut impl Write, file: &Path, dot_only: bool) -> Result<()> {
    let graph = lida_config::load_graph(file)?;
    if !dot_only {
        writeln!(out, "graph {}", graph.path().display())?;
        write!(out, "{}", graph.config.describe())?;
        writeln!(out, "\n# Graphviz DOT")?;
    }
    write!(out, "{}", graph.config.dot())?;
    Ok(())
}

/// The live runs at `args.connect`: each run's components and their inputs as text (unless
/// `--dot`), then every run as one DOT graph, a cluster per run.
fn write_live(out: &mut impl Write, args: &GraphArgs) -> Result<()> {
    let session = args.connect.open()?;
    let all = describe_all(&session)?;
    let tokens = alive_tokens(&session)?;
    let mut runs: BTreeMap<&str, Vec<(&str, &Value)>> = BTreeMap::new();
    for ((run, component), d) in &all {
        runs.entry(run).or_default().push((component, d));
    }
    let mut dot = String::from("digraph lida {\n  rankdir=LR;\n");
    for (run, components) in &runs {
        write_run(out, &mut dot, run, components, &tokens, !args.dot)?;
    }
    dot.push_str("}\n");
    if runs.is_empty() && !args.dot {
        writeln!(out, "no live run at {:?}", args.connect.connect)?;
    }
    if !args.dot {
        writeln!(out, "\n# Graphviz DOT")?;
    }
    write!(out, "{dot}")?;
    Ok(())
}

/// The liveliness tokens of every live component.
fn alive_tokens(session: &Session) -> Result<Vec<String>> {
    let alive = session
        .liveliness()
        .get(keys::ALL_ALIVE)
        .timeout(Duration::from_secs(2))
        .wait()
        .map_err(|e| anyhow!("liveliness query: {e}"))?;
    let mut tokens = Vec::new();
    while let Ok(reply) = alive.recv() {
        if let Ok(sample) = reply.result() {
            tokens.push(sample.key_expr().as_str().to_owned());
        }
    }
    Ok(tokens)
}

/// One live run: its components (alive or not, per `tokens`) and each input with the
/// component producing it, as text to `out` when `text`, and as a DOT cluster added to `dot`.
fn write_run(
    out: &mut impl Write,
    dot: &mut String,
    run: &str,
    components: &[(&str, &Value)],
    tokens: &[String],
    text: bool,
) -> Result<()> {
    if text {
        writeln!(out, "run {run}")?;
    }
    dot.push_str(&format!(
        "  subgraph \"cluster_{run}\" {{\n    label=\"run {run}\";\n"
    ));
    let producer_of: BTreeMap<&str, &str> = components
        .iter()
        .flat_map(|(c, d)| {
            d["outputs"]
                .as_array()
                .into_iter()
                .flatten()
                .filter_map(move |o| o["key"].as_str().map(|k| (k, *c)))
        })
        .collect();
    for (component, d) in components {
        let live = tokens.iter().any(|t| t == &keys::alive(run, component));
        if text {
            writeln!(
                out,
                "  {component:<18} {} pid {}",
                if live { "alive" } else { "NOT ALIVE" },
                d["pid"]
            )?;
        }
        dot.push_str(&format!(
            "    \"{run}/{component}\" [label=\"{component}\"{}];\n",
            if live { "" } else { ", style=dashed" }
        ));
        for input in d["inputs"]
            .as_array()
            .into_iter()
            .flatten()
            .filter_map(Value::as_str)
        {
            if let Some(from) = producer_of.get(input) {
                let port = input.rsplit('/').next().unwrap_or_default();
                let shm = d["shm_inputs"]
                    .as_array()
                    .is_some_and(|a| a.iter().any(|k| k.as_str() == Some(input)));
                if text {
                    // Components of one process: Zenoh's in-session delivery.
                    let same_process = components
                        .iter()
                        .any(|(c, p)| c == from && p["pid"] == d["pid"]);
                    let via = match (shm, same_process) {
                        (true, _) => "shared memory",
                        (false, true) => "zenoh, in process",
                        (false, false) => "zenoh",
                    };
                    writeln!(out, "    ← {from}/{port} ({via})")?;
                }
                // Shared-memory edges bold; Zenoh ones plain.
                dot.push_str(&format!(
                    "    \"{run}/{from}\" -> \"{run}/{component}\" [label=\"{port}\"{}];\n",
                    if shm { ", style=bold" } else { "" }
                ));
            }
        }
    }
    dot.push_str("  }\n");
    Ok(())
}
