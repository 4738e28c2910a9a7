//! `lida policy set`: switch a live run's learning-rate policy. Publishes the request on
//! `lida/<run>/<sms>/learning_rate` and waits for the SMS to report the stamp it took effect
//! at (`.../learning_rate/applied`) or why it refused (`.../learning_rate/rejected`). In
//! lockstep the switch applies at the next reward update and the report names it, so the
//! trace and the recording show exactly where, and `lida replay --verify` reproduces it.

use crate::topic::ConnectArgs;
use anyhow::{Context, Result, anyhow, bail};
use clap::{Args, Subcommand};
use lida_config::ConfigError;
use lida_core::config::{LearningRateConfig, Scope};
use lida_node::policy::{APPLIED_PORT, REJECTED_PORT, SWITCH_PORT};
use lida_sms::{AppliedSwitch, PolicyRegistry, SwitchRejected, SwitchRequest};
use lida_transport::keys;
use std::path::PathBuf;
use std::sync::mpsc;
use std::time::{Duration, SystemTime, UNIX_EPOCH};
use zenoh::Wait;

/// `lida policy ...`
#[derive(Args, Debug)]
pub struct PolicyArgs {
    #[command(subcommand)]
    command: PolicyCommand,
}

#[derive(Subcommand, Debug)]
enum PolicyCommand {
    /// Switch a live run's learning-rate policy (from fresh state; Q and (n, s) are kept).
    Set(SetArgs),
}

/// `lida policy set`.
#[derive(Args, Debug)]
struct SetArgs {
    /// The run.
    #[arg(long)]
    run_id: String,
    /// Only this FSM switches (default: every FSM).
    #[arg(long)]
    fsm: Option<String>,
    /// The SMS component's name in the run's graph.
    #[arg(long, default_value = "sms")]
    sms: String,
    /// The policy (`lida policies` lists them).
    policy: String,
    /// A parameter, `name=value` (repeatable).
    #[arg(long = "param", value_parser = parse_param)]
    params: Vec<(String, f64)>,
    /// The memory's scope, for policies that keep one.
    #[arg(long, value_enum)]
    scope: Option<ScopeArg>,
    /// `policy = script`: the Rhai file (sent with the request: the SMS needs no copy).
    #[arg(long)]
    script: Option<PathBuf>,
    /// `policy = script`: most operations per call.
    #[arg(long)]
    max_operations: Option<u64>,
    /// How long to wait for the SMS's report, in seconds.
    #[arg(long, default_value_t = 10.0)]
    wait_s: f64,
    #[command(flatten)]
    connect: ConnectArgs,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug)]
enum ScopeArg {
    Fsm,
    Entry,
}

fn parse_param(text: &str) -> Result<(String, f64), String> {
    let (name, value) = text
        .split_once('=')
        .ok_or_else(|| format!("`{text}` is not name=value"))?;
    let value = value
        .trim()
        .parse()
        .map_err(|e| format!("`{value}` in `{text}`: {e}"))?;
    Ok((name.trim().to_owned(), value))
}

/// Runs `lida policy`.
pub fn run(args: PolicyArgs) -> Result<()> {
    match args.command {
        PolicyCommand::Set(set) => set_policy(set),
    }
}

/// The policy the flags describe, checked as an agent file's would be.
fn learning_rate(args: &SetArgs) -> Result<LearningRateConfig> {
    let mut config = LearningRateConfig {
        scope: args.scope.map(|s| match s {
            ScopeArg::Fsm => Scope::Fsm,
            ScopeArg::Entry => Scope::Entry,
        }),
        params: args.params.iter().cloned().collect(),
        max_operations: args.max_operations,
        ..LearningRateConfig::named(&args.policy)
    };
    if let Some(file) = &args.script {
        let source = std::fs::read_to_string(file)
            .with_context(|| format!("reading the script {}", file.display()))?;
        lida_sms::policy::compile_script(&source).map_err(|e| ConfigError {
            file: file.clone(),
            line: e.line,
            column: e.column,
            field: None,
            message: e.message,
            suggestion: None,
        })?;
        config.script = Some(file.display().to_string());
        config.script_source = Some(source);
    }
    PolicyRegistry::with_builtins()
        .build(&config)
        .map_err(|e| ConfigError {
            field: Some(e.path.clone()),
            ..ConfigError::file("the command line", e.message.clone())
        })?;
    Ok(config)
}

fn set_policy(args: SetArgs) -> Result<()> {
    keys::check_run_id(&args.run_id)?;
    let learning_rate = learning_rate(&args)?;
    let session = args.connect.open()?;
    let run = &args.run_id;
    let nanos = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    let id = format!("{}-{nanos}", std::process::id());
    let (tx, rx) = mpsc::channel::<Result<AppliedSwitch, SwitchRejected>>();
    let mut subscribers = Vec::new();
    for (port, applied) in [(APPLIED_PORT, true), (REJECTED_PORT, false)] {
        let (tx, key) = (tx.clone(), keys::data(run, &args.sms, port));
        let subscriber = session
            .declare_subscriber(&key)
            .callback(move |sample| {
                let bytes = sample.payload().to_bytes();
                let report = if applied {
                    serde_json::from_slice(&bytes).map(Ok)
                } else {
                    serde_json::from_slice(&bytes).map(Err)
                };
                if let Ok(report) = report {
                    let _ = tx.send(report);
                }
            })
            .wait()
            .map_err(|e| anyhow!("subscribing to {key}: {e}"))?;
        subscribers.push(subscriber);
    }
    let request = SwitchRequest {
        request: Some(id.clone()),
        fsm: args.fsm.clone(),
        learning_rate,
    };
    let key = keys::data(run, &args.sms, SWITCH_PORT);
    session
        .put(&key, lida_transport::encode(&request))
        .wait()
        .map_err(|e| anyhow!("publishing on {key}: {e}"))?;
    wait_for_report(&rx, &id, &args)
}

fn wait_for_report(
    rx: &mpsc::Receiver<Result<AppliedSwitch, SwitchRejected>>,
    id: &str,
    args: &SetArgs,
) -> Result<()> {
    let deadline = std::time::Instant::now() + Duration::from_secs_f64(args.wait_s.max(0.0));
    loop {
        let left = deadline.saturating_duration_since(std::time::Instant::now());
        let report = rx.recv_timeout(left).map_err(|_| {
            anyhow!(
                "no SMS of run `{}` reported the switch within {} s (is the run live, in \
                 learned mode, and its SMS called `{}`?)",
                args.run_id,
                args.wait_s,
                args.sms
            )
        })?;
        match report {
            Ok(applied) if applied.request.as_deref() == Some(id) => {
                let fsm = applied.fsm.as_deref().unwrap_or("every FSM");
                println!(
                    "{}: `{}` in force from trial {} step {}",
                    fsm, applied.learning_rate.policy, applied.trial, applied.step
                );
                return Ok(());
            }
            Err(rejected) if rejected.request.as_deref() == Some(id) => {
                bail!("the SMS refused the switch: {}", rejected.error)
            }
            _ => {}
        }
    }
}
