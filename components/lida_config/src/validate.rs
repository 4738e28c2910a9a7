//! The validation pass: every value checked once, every cross reference resolved.

use crate::modules::AgentModules;
use crate::{ConfigError, Loaded};
use lida_core::InvalidConfig;
pub use lida_core::config::check_world;
use lida_core::config::{AgentConfig, WorldConfig};

/// Validates an agent against the world it will live in, by building its modules.
pub fn validate_agent(agent: &Loaded<AgentConfig>, world: &WorldConfig) -> Result<(), ConfigError> {
    AgentModules::build(&agent.config, world, 0)
        .map(drop)
        .map_err(|e| agent.locate(&e))
}

/// Validates a world against the world schema (`lida_core::config::schema`) and the rules
/// that tie its fields together ([`check_world`]).
pub fn validate_world(world: &Loaded<WorldConfig>) -> Result<(), ConfigError> {
    check_world(&world.config).map_err(|e| world.locate(&blame_the_writer(world, e)))
}

/// The rules between two world fields: the field an error names, and the other one.
const FIELD_PAIRS: &[(&str, &str)] = &[
    ("robot.sensing.range_m", "robot.sensing.far_m"),
    ("robot.sensing.far_m", "robot.sensing.near_m"),
];

/// A rule between two fields broken by the file that set the *other* one (a user's
/// `far_m` above the base's `range_m`) is reported at that file's line: the error names the
/// other field and says where the first one was set.
fn blame_the_writer(world: &Loaded<WorldConfig>, invalid: InvalidConfig) -> InvalidConfig {
    let Some(&(_, other)) = FIELD_PAIRS.iter().find(|(field, _)| *field == invalid.path) else {
        return invalid;
    };
    let writer = |path: &str| {
        world
            .sources
            .iter()
            .position(|s| crate::locate::has_path(&s.text, path))
    };
    match (writer(&invalid.path), writer(other)) {
        (Some(field_at), Some(other_at)) if other_at < field_at => {
            let set = crate::locate::locate_path(&world.sources, &invalid.path, String::new());
            let place = match set.line {
                Some(line) => format!("{}:{line}", set.file.display()),
                None => set.file.display().to_string(),
            };
            let short = invalid.path.rsplit('.').next().unwrap_or(&invalid.path);
            InvalidConfig::new(
                other,
                format!(
                    "breaks a rule of `{short}` (set at {place}): {short} {}",
                    invalid.message
                ),
            )
        }
        _ => invalid,
    }
}

/// Checks that an agent whose learning-rate policy (or a switch's) is `remote` runs on a graph
/// with an external component to serve it: without one, every update would fail.
pub fn validate_agent_graph(
    agent: &Loaded<AgentConfig>,
    graph: &lida_graph::Graph,
) -> Result<(), ConfigError> {
    if graph.externals().next().is_some() {
        return Ok(());
    }
    let sms = &agent.config.sms;
    let remote = std::iter::once(("sms.learning_rate".to_owned(), sms.learning_rate.as_ref()))
        .chain(sms.switch.iter().enumerate().map(|(i, s)| {
            (
                format!("sms.switch[{i}].learning_rate"),
                Some(&s.learning_rate),
            )
        }))
        .find(|(_, lr)| lr.is_some_and(|lr| lr.policy == "remote"));
    match remote {
        Some((path, _)) => Err(agent.locate(&InvalidConfig::new(
            format!("{path}.policy"),
            "a remote policy needs its server, an external component of the graph: run with \
             --graph G.toml that declares it (e.g. agent_configs/graphs/python_policy.toml)",
        ))),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_rule_broken_by_the_users_file_is_reported_at_its_line_not_the_bases() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("w.toml");
        let text = "extends = \"paper_arena.toml\"\n\n[robot.sensing]\nfar_m = 0.5\n";
        std::fs::write(&file, text).unwrap();
        let world = crate::load_world(&file).unwrap();
        let e = validate_world(&world).unwrap_err();
        assert_eq!(e.file, file, "{e}");
        assert_eq!(e.line, Some(4), "{e}");
        assert_eq!(e.field.as_deref(), Some("robot.sensing.far_m"));
        assert!(
            e.message
                .contains("(set at <built-in>/world_configs/paper_arena.toml:")
                && e.message.ends_with("range_m must be at least far_m (0.5)"),
            "{e}"
        );
        // The base's own field set in the user's file is reported there as before.
        std::fs::write(
            &file,
            "extends = \"paper_arena.toml\"\n[robot.sensing]\nrange_m = 0.2\n",
        )
        .unwrap();
        let world = crate::load_world(&file).unwrap();
        let e = validate_world(&world).unwrap_err();
        assert_eq!(
            (e.line, e.field.as_deref()),
            (Some(3), Some("robot.sensing.range_m")),
            "{e}"
        );
    }
}
