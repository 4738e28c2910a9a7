//! External components: any process, in any language, that speaks the documented bus
//! (`docs/components.md`). The launcher starts each with its run in the environment, waits for
//! its liveliness token like any node's, and names it if it dies.

use super::{LaunchError, LaunchOptions};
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

/// Starts `instance` as its command, in its graph's folder, with the run and the agent config
/// (`agent`, from [`agent_json`]) in its environment.
pub(super) fn spawn(
    agent: &str,
    run: &str,
    endpoint: &str,
    instance: &Instance,
    external: &External,
) -> Result<Child, LaunchError> {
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
    Command::new(program)
        .args(args)
        .current_dir(&external.dir)
        .env(RUN_ID_VAR, run)
        .env(ENDPOINT_VAR, endpoint)
        .env(COMPONENT_VAR, &instance.name)
        .env(INPUTS_VAR, serde_json::Value::Object(inputs).to_string())
        .env(OUTPUTS_VAR, serde_json::Value::Object(outputs).to_string())
        .env(AGENT_VAR, agent)
        .stdin(Stdio::null())
        .spawn()
        .map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => failed(format!(
                "no program `{program}` on the PATH or in that folder ({e})"
            )),
            _ => failed(e.to_string()),
        })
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
