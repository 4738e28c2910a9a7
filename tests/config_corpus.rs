//! The config corpus: every file under tests/data/configs is loaded and validated against the
//! paper's arena. `*-valid-*` files must pass; each `*-invalid-*` file states in its header the
//! field its error must name (`# expect-field:`, `-` for none), optionally the line
//! (`# expect-line:`) and the "did you mean" suggestion (`# expect-suggestion:`).

mod common;

use common::{header, paper_world, root, toml_files};
use lida_config::{ConfigError, load_agent, load_world, validate_agent, validate_world};
use std::path::Path;

#[allow(clippy::result_large_err)] // a test helper; see lida_config
fn check(path: &Path) -> Result<(), ConfigError> {
    let name = path.file_name().unwrap().to_string_lossy();
    if name.starts_with("world-") {
        let world = load_world(path)?;
        validate_world(&world)
    } else {
        let agent = load_agent(path)?;
        validate_agent(&agent, &paper_world())
    }
}

#[test]
fn every_corpus_file_passes_or_fails_as_it_says() {
    let files = toml_files(&root().join("tests/data/configs"));
    let (mut valid, mut invalid) = (0, 0);
    for path in &files {
        let text = std::fs::read_to_string(path).unwrap();
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let result = check(path);
        if name.contains("-valid-") {
            valid += 1;
            if let Err(e) = result {
                panic!("{name} should be valid, got: {e}");
            }
            continue;
        }
        assert!(
            name.contains("-invalid-"),
            "{name}: corpus files are *-valid-* or *-invalid-*"
        );
        invalid += 1;
        let error = result.expect_err(&format!("{name} should be rejected"));
        let rendered = error.to_string();
        let field = header(&text, "expect-field")
            .unwrap_or_else(|| panic!("{name}: no expect-field header"));
        if field == "-" {
            assert_eq!(error.field, None, "{name}: {rendered}");
        } else {
            assert_eq!(
                error.field.as_deref(),
                Some(field.as_str()),
                "{name}: {rendered}"
            );
            assert!(
                rendered.contains(&format!("`{field}`")),
                "{name}: the message names the field: {rendered}"
            );
        }
        assert_eq!(
            error.file.file_name(),
            path.file_name(),
            "{name}: the error names this file: {rendered}"
        );
        assert!(
            error.line.is_some(),
            "{name}: the error names a line: {rendered}"
        );
        if let Some(line) = header(&text, "expect-line") {
            assert_eq!(
                error.line,
                Some(line.parse().unwrap()),
                "{name}: {rendered}"
            );
        } else if field != "-" {
            // The line the error names holds the last key of the field (or its table).
            let line = text.lines().nth(error.line.unwrap() - 1).unwrap();
            let last = field.rsplit('.').next().unwrap().split('[').next().unwrap();
            assert!(
                line.contains(last) || line.contains('['),
                "{name}: line {line:?} should hold `{last}`"
            );
        }
        if let Some(s) = header(&text, "expect-suggestion") {
            assert_eq!(
                error.suggestion.as_deref(),
                Some(s.as_str()),
                "{name}: {rendered}"
            );
        }
    }
    assert!(
        valid >= 3 && invalid >= 15,
        "corpus has {valid} valid and {invalid} invalid files"
    );
}

#[test]
fn the_six_conditions_load_and_differ_only_where_they_say() {
    let world = paper_world();
    let load = |name: &str| {
        let agent = load_agent(root().join(format!("agent_configs/{name}.toml"))).unwrap();
        validate_agent(&agent, &world).unwrap();
        agent.config
    };
    let dynamic = load("dynamic");
    assert_eq!(
        dynamic.sms.learning_rate.as_ref().unwrap().policy,
        "dynamic"
    );
    for (name, beta) in [
        ("constant_0.1", 0.1),
        ("constant_0.5", 0.5),
        ("constant_0.9", 0.9),
    ] {
        let c = load(name);
        assert_eq!(c.name, name);
        let lr = c.sms.learning_rate.as_ref().unwrap();
        assert_eq!(lr.policy, "constant");
        assert_eq!(lr.params["beta"], beta);
        assert_eq!(
            c.sms.fsm, dynamic.sms.fsm,
            "{name}: same network as the base"
        );
    }
    assert_eq!(
        load("random").sms.selection,
        lida_core::config::SelectionMode::Random
    );
    assert_eq!(
        load("handcoded").sms.selection,
        lida_core::config::SelectionMode::Handcoded
    );
}

#[test]
fn the_commented_reference_parses_and_equals_the_dynamic_condition() {
    let reference = load_agent(root().join("agent_configs/reference.toml")).unwrap();
    validate_agent(&reference, &paper_world()).unwrap();
    let dynamic = load_agent(root().join("agent_configs/dynamic.toml")).unwrap();
    assert_eq!(reference.config, dynamic.config);
}

#[test]
fn unreadable_and_cyclic_files_are_errors_not_panics() {
    let dir = tempfile::tempdir().unwrap();
    let missing = load_agent(dir.path().join("nope.toml")).unwrap_err();
    assert!(missing.to_string().contains("nope.toml"), "{missing}");
    std::fs::write(dir.path().join("a.toml"), "extends = \"b.toml\"\n").unwrap();
    std::fs::write(dir.path().join("b.toml"), "extends = \"a.toml\"\n").unwrap();
    let cycle = load_agent(dir.path().join("a.toml")).unwrap_err();
    assert!(cycle.message.contains("cycle"), "{cycle}");
}

/// Every key in `value` (a config as JSON), as named in a file: map keys that are names
/// (FSMs) are looked through, and the insides of `set` (world paths) and `params` (policy
/// parameters, documented with their policy) are not keys of the format.
fn keys(value: &serde_json::Value, parent: &str, out: &mut std::collections::BTreeSet<String>) {
    match value {
        serde_json::Value::Object(map) => {
            for (key, child) in map {
                match parent {
                    "set" | "params" => continue,
                    "fsm" => {}
                    _ => {
                        out.insert(key.clone());
                    }
                }
                keys(child, key, out);
            }
        }
        serde_json::Value::Array(items) => items.iter().for_each(|i| keys(i, parent, out)),
        _ => {}
    }
}

/// Whether `text` names `key` as a key (`key =`, `[key]`, `[[a.key]]`, `[key.sub]`), in a
/// comment or not.
fn names_key(text: &str, key: &str) -> bool {
    text.match_indices(key).any(|(at, _)| {
        let before = text[..at].chars().next_back();
        let after = text[at + key.len()..]
            .trim_start_matches(' ')
            .chars()
            .next();
        before.is_none_or(|c| !(c.is_alphanumeric() || c == '_'))
            && matches!(after, Some('=' | ']' | '.'))
    })
}

/// Every key of `config` (as JSON, with every optional key set) named in the reference `file`.
fn assert_documented(config: serde_json::Value, file: &str) {
    let text = std::fs::read_to_string(root().join(file)).unwrap();
    let mut all = std::collections::BTreeSet::new();
    keys(&config, "", &mut all);
    let missing: Vec<&String> = all.iter().filter(|k| !names_key(&text, k)).collect();
    assert!(missing.is_empty(), "{file} does not document {missing:?}");
    assert!(
        all.len() > 40,
        "{} keys: the config really was walked",
        all.len()
    );
}

#[test]
fn the_world_reference_names_every_key_a_world_may_hold() {
    let loaded = load_world(root().join("tests/data/configs/world-valid-every-change.toml"));
    let mut world = loaded.unwrap().config;
    // The keys a world leaves out at their defaults, set, so that they are written out.
    world.walls.push(lida_core::config::WallConfig {
        x: 0.5,
        y: 0.7,
        width: 0.3,
        height: 0.02,
        rotation_deg: 10.0,
    });
    world.robot.sensors[0].enabled = false;
    world.robot.sensors[0].range_m = Some(0.2);
    world.robot.turn_gain = -1.0;
    world.boxes[0].ground_friction = 0.3;
    assert!(world.events.iter().any(|e| e.at.step.is_some()));
    let world = serde_json::to_value(&world).unwrap();
    assert_documented(world, "world_configs/paper_arena.toml");
}

#[test]
fn the_agent_reference_names_every_key_an_agent_may_hold() {
    let mut agent = load_agent(root().join("agent_configs/reference.toml"))
        .unwrap()
        .config;
    agent.sms.tie_break = lida_core::config::TieBreak::First;
    agent.sms.learning_rate.as_mut().unwrap().scope = Some(lida_core::config::Scope::Entry);
    for fsm in agent.sms.fsm.values_mut() {
        fsm.rewards.noise_sd = 0.1;
        fsm.trigger.get_or_insert_with(|| "bump".into());
    }
    let agent = serde_json::to_value(&agent).unwrap();
    assert_documented(agent, "agent_configs/reference.toml");
}
