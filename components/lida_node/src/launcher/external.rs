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
        command: options.agent.display().to_string(),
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
    let (program, args) = external
        .command
        .split_first()
        .ok_or_else(|| LaunchError::Spawn {
            command: instance.name.clone(),
            reason: "no command".into(),
        })?;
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
        .map_err(|e| LaunchError::Spawn {
            command: format!(
                "{} (component `{}`, in {})",
                external.command.join(" "),
                instance.name,
                external.dir.display()
            ),
            reason: e.to_string(),
        })
}
