//! Reading a config file and the chain of bases it `extends`, merged into one TOML table.

use crate::SourceFile;
use crate::error::ConfigError;
use crate::locate::line_column;
use std::path::{Path, PathBuf};
use toml::{Table, Value};

/// The key by which an agent or world file names its base.
pub const EXTENDS: &str = "extends";

/// Most bases in one chain (a guard against runaway chains; cycles are caught separately).
const MAX_DEPTH: usize = 16;

/// Reads `path` and its bases; returns the merged table and the files, most derived first.
pub(crate) fn read_merged(
    path: &Path,
    allow_extends: bool,
) -> Result<(Table, Vec<SourceFile>), ConfigError> {
    let mut chain: Vec<(Table, SourceFile)> = Vec::new();
    let mut next = Some(path.to_path_buf());
    while let Some(current) = next.take() {
        let canonical = current.canonicalize().unwrap_or_else(|_| current.clone());
        if chain
            .iter()
            .any(|(_, s)| s.path.canonicalize().ok().as_ref() == Some(&canonical))
        {
            return Err(ConfigError::file(&current, "`extends` forms a cycle"));
        }
        if chain.len() == MAX_DEPTH {
            return Err(ConfigError::file(
                &current,
                format!("more than {MAX_DEPTH} levels of `extends`"),
            ));
        }
        let source = read(&current)?;
        let mut table = parse(&source)?;
        if let Some(base) = table.remove(EXTENDS) {
            let here = ConfigError {
                field: Some(EXTENDS.into()),
                ..ConfigError::file(&current, "")
            };
            if !allow_extends {
                return Err(ConfigError {
                    message: "only agent and world files may extend another".into(),
                    ..here
                });
            }
            let Value::String(base) = base else {
                return Err(ConfigError {
                    message: "must be a file name (a string)".into(),
                    ..here
                });
            };
            next = Some(crate::shipped::resolve_base(
                &current,
                extends_line(&source.text),
                &base,
            )?);
        }
        chain.push((table, source));
    }
    let mut merged = Table::new();
    let mut sources = Vec::with_capacity(chain.len());
    for (table, source) in chain.into_iter().rev() {
        merge_into(&mut merged, table);
        sources.push(source);
    }
    sources.reverse();
    Ok((merged, sources))
}

/// The line (1-based) of a file's top-level `extends`, found by its text (the parsed table
/// keeps no positions).
fn extends_line(text: &str) -> Option<usize> {
    let line = text.lines().position(|l| {
        l.trim_start()
            .strip_prefix(EXTENDS)
            .is_some_and(|rest| rest.trim_start().starts_with('='))
    })?;
    Some(line + 1)
}

pub(crate) fn read(path: &PathBuf) -> Result<SourceFile, ConfigError> {
    let text = crate::shipped::read_to_string(path)
        .map_err(|e| ConfigError::file(path, format!("cannot read: {e}")))?;
    Ok(SourceFile {
        path: path.clone(),
        text,
    })
}

pub(crate) fn parse(source: &SourceFile) -> Result<Table, ConfigError> {
    source.text.parse::<Table>().map_err(|e| {
        let (line, column) = e.span().map(|s| line_column(&source.text, s.start)).unzip();
        let message = e.message().trim();
        // A key given twice (an input wired twice, say): name it.
        let field = e
            .span()
            .filter(|_| message.contains("duplicate key"))
            .and_then(|s| source.text.get(s))
            .map(|key| key.trim().trim_matches('"').to_owned());
        ConfigError {
            line,
            column,
            field,
            message: format!("invalid TOML: {message}"),
            ..ConfigError::file(&source.path, "")
        }
    })
}

/// Merges `over` into `base`: tables key by key, recursively; other values replace.
pub(crate) fn merge_into(base: &mut Table, over: Table) {
    for (key, value) in over {
        match (base.get_mut(&key), value) {
            (Some(Value::Table(b)), Value::Table(o)) => merge_into(b, o),
            (_, value) => {
                base.insert(key, value);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_merge_and_other_values_replace() {
        let mut base: Table = "a = 1\nlist = [1, 2]\n[t]\nx = 1\ny = 2\n[t.deep]\nz = 3"
            .parse()
            .unwrap();
        let over: Table = "list = [9]\n[t]\ny = 20\n[t.deep]\nw = 4".parse().unwrap();
        merge_into(&mut base, over);
        let want: Table = "a = 1\nlist = [9]\n[t]\nx = 1\ny = 20\n[t.deep]\nz = 3\nw = 4"
            .parse()
            .unwrap();
        assert_eq!(base, want);
    }
}
