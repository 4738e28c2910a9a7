//! The port table is the one home of the port names: each name of `lida_graph::PORTS` (and
//! the stats port) appears as a string literal in at most one non-test source file. Code
//! elsewhere names ports through the table's constants, so a port renamed in the table is
//! renamed everywhere.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap().flatten() {
        let path = entry.path();
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        if path.is_dir() {
            // Integration tests live in `tests/` folders: not sources.
            if name != "tests" && name != "target" {
                rust_files(&path, out);
            }
        } else if name.ends_with(".rs") {
            out.push(path);
        }
    }
}

/// A file's text without its unit tests (`#[cfg(test)]` modules close the files here).
fn non_test_text(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    match text.find("#[cfg(test)]") {
        Some(i) => text[..i].to_owned(),
        None => text,
    }
}

#[test]
fn each_port_name_is_a_literal_in_at_most_one_source_file() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    rust_files(&root.join("components"), &mut files);
    rust_files(&root.join("tools"), &mut files);
    assert!(files.len() > 50, "found the sources");
    let names: Vec<&str> = lida_graph::PORTS
        .iter()
        .map(|p| p.name)
        .chain([
            lida_graph::ports::STATS_PORT,
            lida_graph::ports::CHECKPOINT_PORT,
        ])
        .collect();
    // Words that are port names and also something else: a script's `ctx.trial` is the
    // update's trial, not the environment's `trial` port.
    let other_uses = [
        ("trial", "components/lida_sms/src/policy/script_context.rs"),
        // A run report's JSON: each trial's index.
        ("trial", "components/lida_report/src/provenance.rs"),
    ];
    let mut found: BTreeMap<&str, Vec<String>> = BTreeMap::new();
    for file in &files {
        let text = non_test_text(file);
        for name in &names {
            let rel = file.strip_prefix(&root).unwrap().display().to_string();
            if other_uses.contains(&(name, rel.as_str())) {
                continue;
            }
            if text.contains(&format!("\"{name}\"")) {
                let rel = file.strip_prefix(&root).unwrap().display().to_string();
                let entry = found.entry(name).or_default();
                if !entry.contains(&rel) {
                    entry.push(rel);
                }
            }
        }
    }
    let twice: Vec<String> = found
        .iter()
        .filter(|(_, files)| files.len() > 1)
        .map(|(name, files)| format!("\"{name}\" in {}", files.join(", ")))
        .collect();
    assert!(twice.is_empty(), "port names outside the table: {twice:#?}");
    assert!(
        found.len() >= 10,
        "the table's own file names them: {found:?}"
    );
}
