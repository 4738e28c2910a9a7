//! The graph corpus: every file under tests/data/graphs is loaded as a graph, and its params
//! checked against the reference agent (as `lida run` does). `valid-*` files must pass; each
//! `invalid-*` file states in its header the field its error must name (`# expect-field:`),
//! optionally the line (`# expect-line:`) and the "did you mean" suggestion
//! (`# expect-suggestion:`, `-` for none). The shipped graphs must pass too.

mod common;

use common::{header, root, toml_files};
use lida_config::{ConfigError, Loaded};
use lida_graph::Graph;
use std::path::Path;

/// Loads the graph at `path` and checks its params as a run of the reference agent would.
fn load_graph(path: &Path) -> Result<Loaded<Graph>, ConfigError> {
    let graph = lida_config::load_graph(path)?;
    let agent = lida_config::load_agent(root().join("agent_configs/reference.toml")).unwrap();
    let world = lida_config::load_world(root().join("world_configs/paper_arena.toml")).unwrap();
    lida_runtime::registry::check_params(&agent, &world.config, &graph)?;
    Ok(graph)
}

#[test]
fn every_corpus_graph_passes_or_fails_as_it_says() {
    let (mut valid, mut invalid) = (0, 0);
    for path in toml_files(&root().join("tests/data/graphs")) {
        let text = std::fs::read_to_string(&path).unwrap();
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let result = load_graph(path.as_path());
        if name.starts_with("valid-") {
            valid += 1;
            if let Err(e) = result {
                panic!("{name} should be valid, got: {e}");
            }
            continue;
        }
        assert!(name.starts_with("invalid-"), "{name}: valid-* or invalid-*");
        invalid += 1;
        let error = result.expect_err(&format!("{name} should be rejected"));
        let rendered = error.to_string();
        assert!(
            rendered.starts_with(&format!("{}:", path.display())),
            "{name}: the message names the file: {rendered}"
        );
        assert!(error.line.is_some(), "{name}: a line: {rendered}");
        let field = header(&text, "expect-field").expect("an expect-field header");
        assert_eq!(
            error.field.as_deref(),
            Some(field.as_str()),
            "{name}: {rendered}"
        );
        assert!(
            rendered.contains(&format!("`{field}`")),
            "{name}: {rendered}"
        );
        if let Some(line) = header(&text, "expect-line") {
            assert_eq!(
                error.line,
                Some(line.parse().unwrap()),
                "{name}: {rendered}"
            );
        }
        if let Some(s) = header(&text, "expect-suggestion") {
            let want = (s != "-").then_some(s);
            assert_eq!(error.suggestion, want, "{name}: {rendered}");
        }
    }
    assert!(
        valid >= 2 && invalid >= 10,
        "{valid} valid, {invalid} invalid"
    );
}

#[test]
fn the_shipped_graphs_are_valid() {
    let files = toml_files(&root().join("agent_configs/graphs"));
    assert!(
        files.len() >= 2,
        "lida_cycle.toml and python_attention.toml"
    );
    for path in files {
        if let Err(e) = load_graph(path.as_path()) {
            panic!("{}: {e}", path.display());
        }
    }
}
