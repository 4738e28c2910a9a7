//! Learning-rate scripts: an agent whose policy is `script` names a Rhai file, relative to the
//! agent file that says so. The loader reads it into the config (`script_source`), so that the
//! config carries it wherever it goes (nodes on other hosts, recordings, replays), and checks
//! its syntax, so that a mistake is an error at `script:line:col` before anything runs.

use crate::locate::locate_path;
use crate::{ConfigError, Loaded};
use lida_core::config::{AgentConfig, LearningRateConfig};
use std::path::Path;

/// The policy whose configs name a script.
const SCRIPT: &str = "script";

/// Reads and checks every script the agent's policies (and its switches') name.
pub(crate) fn read_scripts(agent: &mut Loaded<AgentConfig>) -> Result<(), ConfigError> {
    let sources = agent.sources.clone();
    let sms = &mut agent.config.sms;
    let mut configs: Vec<(String, &mut LearningRateConfig)> = Vec::new();
    if let Some(lr) = sms.learning_rate.as_mut() {
        configs.push(("sms.learning_rate".into(), lr));
    }
    for (i, switch) in sms.switch.iter_mut().enumerate() {
        configs.push((
            format!("sms.switch[{i}].learning_rate"),
            &mut switch.learning_rate,
        ));
    }
    for (path, config) in configs {
        let at = |field: &str, message: String| {
            locate_path(&sources, &format!("{path}.{field}"), message)
        };
        if config.script_source.is_some() {
            let message = "is filled in by the loader from `script`: name the file there".into();
            return Err(at("script_source", message));
        }
        if config.policy != SCRIPT {
            continue;
        }
        let Some(script) = config.script.clone() else {
            let message =
                "policy = \"script\" needs the script's file: script = \"policies/my_rule.rhai\""
                    .into();
            return Err(at("policy", message));
        };
        let here = at(SCRIPT, String::new());
        let dir = here.file.parent().unwrap_or(Path::new("."));
        let file = dir.join(&script);
        let source = crate::shipped::read_to_string(&file)
            .map_err(|e| at(SCRIPT, format!("cannot read `{}`: {e}", file.display())))?;
        lida_sms::policy::compile_script(&source).map_err(|e| ConfigError {
            file: file.clone(),
            line: e.line,
            column: e.column,
            field: Some(format!("{path}.{SCRIPT}")),
            message: e.message,
            suggestion: None,
        })?;
        config.script_source = Some(source);
    }
    Ok(())
}
