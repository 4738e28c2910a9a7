//! A TOML file read and parsed, kept with its text, so that an error found after parsing (a
//! sweep's axis, a lab task's policy) still names the file, line and column it came from.

use crate::ConfigError;
use crate::locate::line_column;
use serde::de::DeserializeOwned;
use std::path::{Path, PathBuf};

/// A file of type `T` read and parsed, with its text (stored in results, and for error lines).
#[derive(Clone, Debug)]
pub struct LocatedFile<T> {
    /// Where it was read from.
    pub path: PathBuf,
    /// Its text, as given.
    pub text: String,
    /// Its contents.
    pub spec: T,
}

impl<T: DeserializeOwned> LocatedFile<T> {
    /// Reads and parses the file at `path`.
    pub fn read(path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| ConfigError::file(path, format!("cannot read: {e}")))?;
        Self::parse(path, text)
    }

    /// Parses `text`, the file at `path`: a TOML error names its line and column.
    pub fn parse(path: &Path, text: String) -> Result<Self, ConfigError> {
        let spec: T = toml::from_str(&text).map_err(|e| {
            let (line, column) = e.span().map(|s| line_column(&text, s.start)).unzip();
            ConfigError {
                line,
                column,
                message: e.message().trim().to_owned(),
                ..ConfigError::file(path, "")
            }
        })?;
        Ok(Self {
            path: path.to_path_buf(),
            text,
            spec,
        })
    }
}

impl<T> LocatedFile<T> {
    /// The directory relative files are named from.
    pub fn dir(&self) -> &Path {
        self.path.parent().unwrap_or(Path::new(""))
    }

    /// The 1-based line and column of byte `offset` of the file.
    pub fn line_column(&self, offset: usize) -> (usize, usize) {
        line_column(&self.text, offset)
    }

    /// An error at byte `offset` of the file, about `field`.
    pub fn error_at(&self, offset: usize, field: &str, message: impl Into<String>) -> ConfigError {
        let (line, column) = self.line_column(offset);
        ConfigError {
            line: Some(line),
            column: Some(column),
            field: Some(field.to_owned()),
            message: message.into(),
            ..ConfigError::file(&self.path, "")
        }
    }

    /// An error about `field`, located at the first line that starts with `key` (the file's
    /// start if none does).
    pub fn error_about(&self, key: &str, field: &str, message: impl Into<String>) -> ConfigError {
        let offset = self
            .text
            .lines()
            .scan(0, |at, line| {
                let start = *at;
                *at += line.len() + 1;
                Some((start, line))
            })
            .find(|(_, line)| line.trim_start().starts_with(key))
            .map_or(0, |(start, _)| start);
        self.error_at(offset, field, message)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Spec {
        #[allow(dead_code)]
        name: String,
    }

    #[test]
    fn errors_name_the_file_line_and_column() {
        let path = Path::new("dir/x.toml");
        let text = "# comment\nname = \"a\"\nother = 1\n";
        let err = LocatedFile::<Spec>::parse(path, text.to_owned()).unwrap_err();
        assert_eq!((err.line, err.column), (Some(3), Some(1)), "{err}");
        let file = LocatedFile::<Spec>::parse(path, "\nname = \"a\"\n".to_owned()).unwrap();
        assert_eq!(file.dir(), Path::new("dir"));
        let err = file.error_about("name", "name", "bad");
        assert_eq!((err.line, err.field.as_deref()), (Some(2), Some("name")));
        assert_eq!(file.error_about("nowhere", "f", "m").line, Some(1));
    }
}
