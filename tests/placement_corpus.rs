//! The placement corpus: every file under tests/data/placements is loaded and checked against
//! the graph's components (`lida_node::placement::Placement::load`). `*-valid-*` files must
//! pass; each `*-invalid-*` file states in its header the field its error must name
//! (`# expect-field:`), optionally the line (`# expect-line:`) and the "did you mean"
//! suggestion (`# expect-suggestion:`). The shipped examples (examples/placements) must pass.

mod common;

use common::{header, root, toml_files};
use lida_config::ConfigError;
use lida_node::placement::Placement;
use std::path::Path;

/// The paper's graph, whose components placements place.
fn graph() -> lida_graph::Graph {
    lida_config::default_graph().config
}

/// The checks of one invalid file's error against its header.
fn assert_error_as_stated(name: &str, text: &str, path: &Path, error: &ConfigError) {
    let rendered = error.to_string();
    let field =
        header(text, "expect-field").unwrap_or_else(|| panic!("{name}: no expect-field header"));
    assert_eq!(
        error.field.as_deref(),
        Some(field.as_str()),
        "{name}: {rendered}"
    );
    assert!(
        rendered.contains(&format!("`{field}`")),
        "{name}: the message names the field: {rendered}"
    );
    assert_eq!(
        error.file.file_name(),
        path.file_name(),
        "{name}: the error names this file: {rendered}"
    );
    let line = error
        .line
        .unwrap_or_else(|| panic!("{name}: the error names no line: {rendered}"));
    assert!(
        error.column.is_some(),
        "{name}: the error names a column: {rendered}"
    );
    assert!(
        rendered.contains(&format!("{name}:{line}:")),
        "{name}: file:line in the message: {rendered}"
    );
    if let Some(expected) = header(text, "expect-line") {
        assert_eq!(
            line,
            expected.parse::<usize>().unwrap(),
            "{name}: {rendered}"
        );
    }
    assert_eq!(
        error.suggestion,
        header(text, "expect-suggestion"),
        "{name}: {rendered}"
    );
}

#[test]
fn every_placement_in_the_corpus_passes_or_fails_as_it_says() {
    let (mut valid, mut invalid) = (0, 0);
    for path in toml_files(&root().join("tests/data/placements")) {
        let text = std::fs::read_to_string(&path).unwrap();
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let result = Placement::load(&path, &graph());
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
        assert_error_as_stated(&name, &text, &path, &error);
    }
    assert!(
        valid >= 2 && invalid >= 12,
        "corpus has {valid} valid and {invalid} invalid placements"
    );
}

#[test]
fn the_valid_corpus_files_mean_what_they_say() {
    use lida_node::placement::{RecorderCore, Transport};
    let every = Placement::load(
        &root().join("tests/data/placements/placement-valid-every-option.toml"),
        &graph(),
    )
    .unwrap();
    assert_eq!(every.frames, Some(Transport::Shm));
    assert_eq!(every.messages, Some(Transport::Zenoh));
    assert_eq!(every.spin_us, Some(10_000));
    assert_eq!(every.recorder_core, Some(RecorderCore::Shared));
    assert!(!every.recorder_has_own_core());
    assert_eq!(every.processes.len(), 2);
    assert!(every.processes.iter().all(|p| p.host == "local"));
    let hosts = Placement::load(
        &root().join("tests/data/placements/placement-valid-three-hosts.toml"),
        &graph(),
    )
    .unwrap();
    assert_eq!((hosts.frames, hosts.spin_us), (None, None));
    assert!(hosts.recorder_has_own_core());
    assert_eq!(hosts.processes[3].host, "action-host");
}

#[test]
fn the_example_placements_are_valid() {
    let files = toml_files(&root().join("examples/placements"));
    assert!(files.len() >= 4, "examples: {files:?}");
    for path in files {
        let placement = Placement::load(&path, &graph()).unwrap_or_else(|e| panic!("{e}"));
        assert!(placement.check(&graph()).is_ok(), "{}", path.display());
    }
}

#[test]
fn unreadable_placements_are_errors_not_panics() {
    let dir = tempfile::tempdir().unwrap();
    let missing = Placement::load(&dir.path().join("nope.toml"), &graph()).unwrap_err();
    assert!(missing.to_string().contains("nope.toml"), "{missing}");
    let garbage = dir.path().join("garbage.toml");
    std::fs::write(&garbage, "[[process]\ncomponents = 3\n").unwrap();
    let error = Placement::load(&garbage, &graph()).unwrap_err();
    assert!(error.to_string().contains("garbage.toml"), "{error}");
    assert_eq!(error.line, Some(1), "{error}");
    let extends = dir.path().join("extends.toml");
    std::fs::write(&extends, "extends = \"base.toml\"\n").unwrap();
    let error = Placement::load(&extends, &graph()).unwrap_err();
    assert_eq!(error.field.as_deref(), Some("extends"), "{error}");
}
