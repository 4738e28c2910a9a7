//! External components: any process, in any language, that speaks the documented bus
//! (`docs/components.md`). The launcher starts each with its run in the environment, waits for
//! its liveliness token like any node's, and names it if it dies. One placed on a host with
//! an ssh entry runs there, under a `lida node` that the launcher starts over ssh
//! (`crate::external_node`); on a host without one, that command is printed.

use super::children::Children;
use super::{LaunchError, LaunchOptions};
use crate::placement::LOCAL_HOST;
use crate::shipped::ShippedRun;
use crate::shipped_external::ShippedExternal;
use lida_graph::{External, Instance};
use std::process::{Child, Command, Stdio};

/// The run id, for the component's keys `lida/<run>/...`.
pub const RUN_ID_VAR: &str = "LIDA_RUN_ID";
/// The Zenoh endpoint to connect to (as a client).
pub const ENDPOINT_VAR: &str = "LIDA_ENDPOINT";
/// The component's instance name in the graph: the `<component>` of its keys.
pub const COMPONENT_VAR: &str = "LIDA_COMPONENT";
/// Its inputs as a JSON object: input port → the key it reads (`lida/<run>/<from>/<port>`).
pub const INPUTS_VAR: &str = "LIDA_INPUTS";
/// Its outputs as a JSON object: output port → the key it publishes on.
pub const OUTPUTS_VAR: &str = "LIDA_OUTPUTS";
/// The run's agent config, merged over its bases, as JSON (what the built-in modules are
/// built from).
pub const AGENT_VAR: &str = "LIDA_AGENT_JSON";

/// The run's agent config as the JSON every external is given ([`AGENT_VAR`]), read once.
pub(super) fn agent_json(options: &LaunchOptions) -> Result<String, LaunchError> {
    let agent = lida_config::load_agent(&options.agent).map_err(Box::new)?;
    serde_json::to_string(&agent.config).map_err(|e| LaunchError::Spawn {
        what: "the external components".into(),
        command: options.agent.display().to_string(),
        dir: String::new(),
        reason: format!("cannot write the agent config as JSON: {e}"),
    })
}

/// A Zenoh config file to open its session from (credentials, TLS), when the run has one.
pub const ZENOH_CONFIG_VAR: &str = "LIDA_ZENOH_CONFIG";

/// What every external component of a run is given in its environment.
pub(crate) struct RunEnv<'a> {
    /// The agent config as JSON ([`agent_json`]).
    pub(crate) agent: &'a str,
    /// The run id.
    pub(crate) run: &'a str,
    /// The router, as seen from the component's host.
    pub(crate) endpoint: &'a str,
    /// The run's Zenoh config file on the component's host.
    pub(crate) zenoh_config: Option<&'a std::path::Path>,
}

/// Starts `instance` as its command, in its graph's folder, with the run (`env`) in its
/// environment; `edit` may add to the command first.
pub(crate) fn spawn(
    env: &RunEnv,
    instance: &Instance,
    external: &External,
    edit: impl FnOnce(&mut Command),
) -> Result<Child, LaunchError> {
    let run = env.run;
    let inputs: serde_json::Map<String, serde_json::Value> = instance
        .inputs
        .iter()
        .map(|i| (i.port.clone(), crate::node::key_of(run, &i.from).into()))
        .collect();
    let outputs: serde_json::Map<String, serde_json::Value> = instance
        .outputs
        .iter()
        .map(|o| {
            let key = lida_transport::keys::data(run, &instance.name, &o.port);
            (o.port.clone(), key.into())
        })
        .collect();
    let failed = |reason: String| LaunchError::Spawn {
        what: format!("component `{}`", instance.name),
        command: external.command.join(" "),
        dir: external.dir.display().to_string(),
        reason,
    };
    let (program, args) = external
        .command
        .split_first()
        .ok_or_else(|| failed("no command".into()))?;
    if !external.dir.is_dir() {
        return Err(failed("that folder does not exist".into()));
    }
    let mut command = Command::new(program);
    command
        .args(args)
        .current_dir(&external.dir)
        .env(RUN_ID_VAR, run)
        .env(ENDPOINT_VAR, env.endpoint)
        .env(COMPONENT_VAR, &instance.name)
        .env(INPUTS_VAR, serde_json::Value::Object(inputs).to_string())
        .env(OUTPUTS_VAR, serde_json::Value::Object(outputs).to_string())
        .env(AGENT_VAR, env.agent)
        .stdin(Stdio::null());
    if let Some(file) = env.zenoh_config {
        command.env(ZENOH_CONFIG_VAR, file);
    }
    edit(&mut command);
    command.spawn().map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => failed(format!(
            "no program `{program}` on the PATH or in that folder ({e})"
        )),
        _ => failed(e.to_string()),
    })
}

/// Starts the graph's external components where the placement puts them: on this host; on a
/// host with an ssh entry, as `lida node NAME --run-stdin` there, given the run and the
/// component's files ([`ShippedExternal`]) on its standard input; elsewhere, its command is
/// printed for someone to run there.
pub(super) fn start_all(
    options: &LaunchOptions,
    endpoint: &str,
    children: &mut Children,
) -> Result<(), LaunchError> {
    let graph = &options.graph;
    if graph.externals().next().is_none() {
        return Ok(());
    }
    let run = options.protocol.run_id.as_str();
    let agent = agent_json(options)?;
    let zenoh_config = options
        .zenoh_config
        .as_deref()
        .map(|p| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf()));
    let env = RunEnv {
        agent: &agent,
        run,
        endpoint,
        zenoh_config: zenoh_config.as_deref(),
    };
    for (instance, external) in graph.externals() {
        let name = instance.name.as_str();
        let host = options.placement.host_of(name).unwrap_or(LOCAL_HOST);
        if host == LOCAL_HOST {
            let child = spawn(&env, instance, external, |_| {})?;
            children.children.push((name.to_owned(), child));
            continue;
        }
        let Some((entry, ssh)) = options.placement.ssh_host(host).zip(children.ssh.as_ref()) else {
            println!(
                "on host {host}: {}",
                manual_command(options, run, endpoint, name)
            );
            continue;
        };
        let shipped = |e: crate::shipped::ShipError| LaunchError::Remote {
            host: host.to_owned(),
            reason: format!("cannot ship component `{name}`: {e}"),
        };
        let mut line = ShippedRun::read(
            &options.agent,
            &options.world,
            options.graph_file.as_deref(),
            options.zenoh_config.as_deref(),
        )
        .map_err(shipped)?;
        line.external =
            Some(ShippedExternal::of(name, external, entry.env.clone()).map_err(shipped)?);
        let args = [
            "node",
            name,
            "--run-id",
            run,
            "--connect",
            endpoint,
            "--run-stdin",
        ]
        .map(String::from);
        let (child, streams) = ssh.spawn(host, name, &args, Some(&line.to_line()))?;
        children.add_remote(name, host, child, streams);
    }
    Ok(())
}

/// The command that runs external component `name` by hand on another host, from the same
/// files at the same paths there.
fn manual_command(options: &LaunchOptions, run: &str, endpoint: &str, name: &str) -> String {
    let mut words = vec![
        options.exe.display().to_string(),
        "node".into(),
        name.into(),
        "--agent".into(),
        options.agent.display().to_string(),
        "--world".into(),
        options.world.display().to_string(),
        "--run-id".into(),
        run.into(),
        "--connect".into(),
        endpoint.into(),
    ];
    for (flag, file) in [
        ("--graph", &options.graph_file),
        ("--zenoh-config", &options.zenoh_config),
    ] {
        if let Some(file) = file {
            words.extend([flag.to_owned(), file.display().to_string()]);
        }
    }
    words.join(" ")
}

/// Answers `@describe` for the external `instance` (process `pid`), as a built-in node
/// answers for itself: an external need not know the query, yet `lida topic list` and `lida
/// graph` show it with its ports.
pub(super) fn describe(
    session: &zenoh::Session,
    run: &str,
    instance: &Instance,
    pid: Option<u32>,
) -> Result<zenoh::query::Queryable<()>, lida_transport::TransportError> {
    use zenoh::Wait;
    let name = instance.name.as_str();
    let key = lida_transport::keys::describe(run, name);
    let description = serde_json::json!({
        "component": name,
        "pid": pid,
        "external": true,
        "inputs": instance.inputs.iter().map(|i| crate::node::key_of(run, &i.from)).collect::<Vec<_>>(),
        "shm_inputs": Vec::<String>::new(),
        "outputs": instance.outputs.iter().map(|o| serde_json::json!({
            "key": lida_transport::keys::data(run, name, &o.port),
            "type": o.message.name(),
        })).collect::<Vec<_>>(),
    })
    .to_string();
    let reply_key = key.clone();
    session
        .declare_queryable(&key)
        .callback(move |query| {
            if let Err(e) = query.reply(&reply_key, description.clone()).wait() {
                tracing::debug!("describe reply failed: {e}");
            }
        })
        .wait()
        .map_err(|e| lida_transport::TransportError::declare("queryable", &key, e))
}
