//! `lida param get|set`: any instance's parameters of a live run. `set` publishes a
//! `ParamRequest` on `lida/<run>/<instance>/param` and waits for the instance to say the cycle
//! the change took effect at (`.../param/applied`) or why it refused it (`.../param/rejected`,
//! the error naming the field, checked as at load). `get` asks
//! `lida/<run>/<instance>/@params` for the parameters in force. Each change is an event of
//! the run: in its trace, its report and its recording, and `lida replay --verify` makes it
//! again where it took effect.

use crate::topic::ConnectArgs;
use anyhow::{Result, anyhow, bail};
use clap::{Args, Subcommand};
use lida_graph::ports::{PARAM_APPLIED_PORT, PARAM_PORT, PARAM_QUERY, PARAM_REJECTED_PORT};
use lida_runtime::{ParamChange, ParamRejected, ParamRequest};
use lida_transport::keys;
use std::sync::mpsc;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};
use zenoh::Wait;

/// `lida param ...`
#[derive(Args, Debug)]
pub struct ParamArgs {
    #[command(subcommand)]
    command: ParamCommand,
}

#[derive(Subcommand, Debug)]
enum ParamCommand {
    /// Print an instance's parameters in force (all of them, or one field), as JSON.
    Get(GetArgs),
    /// Change an instance's parameter from the next cycle its kind allows (a kind that keeps
    /// state across trials: the next trial's start).
    Set(SetArgs),
}

/// `lida param get`.
#[derive(Args, Debug)]
struct GetArgs {
    /// The run.
    #[arg(long)]
    run_id: String,
    /// `INSTANCE` or `INSTANCE.FIELD` (dotted for a nested field).
    target: String,
    /// How long to wait for the answer, in seconds.
    #[arg(long, default_value_t = 10.0)]
    wait_s: f64,
    #[command(flatten)]
    connect: ConnectArgs,
}

/// `lida param set`.
#[derive(Args, Debug)]
struct SetArgs {
    /// The run.
    #[arg(long)]
    run_id: String,
    /// `INSTANCE.FIELD` (dotted for a nested field: `sms.epsilon`).
    target: String,
    /// The new value: JSON (`0.2`, `-1`, `true`, `"name"`, `[1, 2]`), else taken as a string.
    #[arg(allow_negative_numbers = true)]
    value: String,
    /// How long to wait for the instance's answer, in seconds.
    #[arg(long, default_value_t = 10.0)]
    wait_s: f64,
    #[command(flatten)]
    connect: ConnectArgs,
}

/// Runs `lida param`.
pub fn run(args: ParamArgs) -> Result<()> {
    match args.command {
        ParamCommand::Get(get) => get_params(get),
        ParamCommand::Set(set) => set_param(set),
    }
}

/// `INSTANCE.FIELD` as its two parts (the field may be empty for `get`).
fn split_target(target: &str) -> Result<(&str, &str)> {
    let (instance, field) = target.split_once('.').unwrap_or((target, ""));
    if instance.is_empty() {
        bail!(
            "`{target}`: expected INSTANCE.FIELD (an instance of the run's graph, then its field)"
        );
    }
    Ok((instance, field))
}

/// A value as typed: JSON if it parses, else the text as a string.
fn parse_value(text: &str) -> serde_json::Value {
    serde_json::from_str(text).unwrap_or_else(|_| serde_json::Value::String(text.to_owned()))
}

/// The parameters instance `instance` of run `run` has in force, as a JSON object (asked on
/// its `@params`, waiting up to `timeout`).
pub fn ask(
    session: &zenoh::Session,
    run: &str,
    instance: &str,
    timeout: Duration,
) -> Result<serde_json::Value> {
    let key = keys::data(run, instance, PARAM_QUERY);
    let replies = session
        .get(&key)
        .timeout(timeout)
        .wait()
        .map_err(|e| anyhow!("asking {key}: {e}"))?;
    let reply = replies.recv().map_err(|_| {
        anyhow!(
            "no instance `{instance}` of run `{run}` answered within {} s (is the run live, and \
             `{instance}` a module of its graph?)",
            timeout.as_secs_f64()
        )
    })?;
    match reply.result() {
        Ok(sample) => Ok(serde_json::from_slice(&sample.payload().to_bytes())?),
        Err(e) => bail!("{}", String::from_utf8_lossy(&e.payload().to_bytes())),
    }
}

/// Asks instance `instance` of run `run` to set `field` to `value` and waits up to `timeout`
/// for its answer: the change made, with the cycle it took effect at, or why it refused.
pub fn set(
    session: &zenoh::Session,
    run: &str,
    instance: &str,
    field: &str,
    value: serde_json::Value,
    timeout: Duration,
) -> Result<ParamChange> {
    let nanos = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    let id = format!("{}-{nanos}", std::process::id());
    let (tx, rx) = mpsc::channel::<Result<ParamChange, ParamRejected>>();
    let mut subscribers = Vec::new();
    for (port, applied) in [(PARAM_APPLIED_PORT, true), (PARAM_REJECTED_PORT, false)] {
        let (tx, key) = (tx.clone(), keys::data(run, instance, port));
        let subscriber = session
            .declare_subscriber(&key)
            .callback(move |sample| {
                let bytes = sample.payload().to_bytes();
                let report = match applied {
                    true => serde_json::from_slice(&bytes).map(Ok),
                    false => serde_json::from_slice(&bytes).map(Err),
                };
                if let Ok(report) = report {
                    let _ = tx.send(report);
                }
            })
            .wait()
            .map_err(|e| anyhow!("subscribing to {key}: {e}"))?;
        subscribers.push(subscriber);
    }
    let request = ParamRequest {
        instance: instance.to_owned(),
        field: field.to_owned(),
        value,
        request: Some(id.clone()),
    };
    let key = keys::data(run, instance, PARAM_PORT);
    session
        .put(&key, lida_transport::encode(&request))
        .wait()
        .map_err(|e| anyhow!("publishing on {key}: {e}"))?;
    let deadline = Instant::now() + timeout;
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        let report = rx.recv_timeout(left).map_err(|_| {
            anyhow!(
                "no instance `{instance}` of run `{run}` answered within {} s (is the run live, \
                 and `{instance}` a module of its graph?)",
                timeout.as_secs_f64()
            )
        })?;
        match report {
            Ok(change) if change.request.as_deref() == Some(id.as_str()) => return Ok(change),
            Err(rejected) if rejected.request.as_deref() == Some(id.as_str()) => {
                bail!("`{instance}` refused the change: {}", rejected.error)
            }
            _ => {}
        }
    }
}

fn get_params(args: GetArgs) -> Result<()> {
    keys::check_run_id(&args.run_id)?;
    let (instance, field) = split_target(&args.target)?;
    let session = args.connect.open()?;
    let timeout = Duration::from_secs_f64(args.wait_s.max(0.0));
    let params = ask(&session, &args.run_id, instance, timeout)?;
    let mut value = &params;
    for part in field.split('.').filter(|p| !p.is_empty()) {
        value = value
            .get(part)
            .ok_or_else(|| anyhow!("{}: `{instance}` has no parameter `{part}`", args.target))?;
    }
    println!("{}", serde_json::to_string_pretty(value)?);
    Ok(())
}

fn set_param(args: SetArgs) -> Result<()> {
    keys::check_run_id(&args.run_id)?;
    let (instance, field) = split_target(&args.target)?;
    if field.is_empty() {
        bail!("`{}`: expected INSTANCE.FIELD", args.target);
    }
    let session = args.connect.open()?;
    let timeout = Duration::from_secs_f64(args.wait_s.max(0.0));
    let value = parse_value(&args.value);
    let change = set(&session, &args.run_id, instance, field, value, timeout)?;
    println!(
        "{} from trial {} step {}",
        change.describe(),
        change.trial,
        change.step
    );
    Ok(())
}
