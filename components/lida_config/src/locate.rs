//! Turning a field path (`sms.fsm.pusher.trigger`, `robot.sensor[2].name`) into a file and a
//! line: the path is looked up in each source, most derived first, with spans from toml's
//! spanned parser.

use crate::SourceFile;
use crate::error::{ConfigError, did_you_mean};
use lida_core::InvalidConfig;
use toml::de::{DeTable, DeValue};

/// 1-based line and column of byte `offset` in `text`.
pub(crate) fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

#[derive(Debug, PartialEq)]
enum Segment {
    Key(String),
    Index(usize),
}

fn segments(path: &str) -> Vec<Segment> {
    let mut out = Vec::new();
    for part in split_path(path) {
        if let Some(quoted) = part.strip_prefix('"').and_then(|p| p.strip_suffix('"')) {
            out.push(Segment::Key(quoted.to_owned()));
            continue;
        }
        let mut rest = part;
        if let Some(open) = rest.find('[') {
            if open > 0 {
                out.push(Segment::Key(rest[..open].to_owned()));
            }
            rest = &rest[open..];
            while let Some(stripped) = rest.strip_prefix('[') {
                let Some(close) = stripped.find(']') else {
                    break;
                };
                if let Ok(i) = stripped[..close].parse() {
                    out.push(Segment::Index(i));
                }
                rest = &stripped[close + 1..];
            }
        } else {
            out.push(Segment::Key(rest.to_owned()));
        }
    }
    out
}

/// `path` split at the dots outside quotes: `event[0].set."box.*.mass"` is `event[0]`, `set`
/// and `"box.*.mass"` (a world path is one quoted key of a `set` table).
fn split_path(path: &str) -> Vec<&str> {
    let mut parts = Vec::new();
    let (mut start, mut quoted) = (0, false);
    for (i, c) in path.char_indices() {
        match c {
            '"' => quoted = !quoted,
            '.' if !quoted => {
                parts.push(&path[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    parts.push(&path[start..]);
    parts.retain(|p| !p.is_empty());
    parts
}

/// How far `path` reaches into `text`: (segments matched, byte offset of the deepest match).
fn find(text: &str, path: &[Segment]) -> Option<(usize, usize)> {
    let root = DeTable::parse(text).ok()?;
    let mut best = None;
    let mut table: Option<&DeTable<'_>> = Some(root.get_ref());
    let mut value: Option<&DeValue<'_>> = None;
    for (depth, segment) in path.iter().enumerate() {
        let found = match (segment, table, value) {
            (Segment::Key(k), Some(t), _) => t
                .iter()
                .find(|(key, _)| key.get_ref() == k)
                .map(|(key, v)| (key.span().start, v.get_ref())),
            (Segment::Index(i), _, Some(DeValue::Array(a))) => {
                a.get(*i).map(|v| (v.span().start, v.get_ref()))
            }
            _ => None,
        };
        let Some((offset, v)) = found else { break };
        best = Some((depth + 1, offset));
        table = match v {
            DeValue::Table(t) => Some(t),
            _ => None,
        };
        value = Some(v);
    }
    best
}

/// Whether `text` writes the whole of `path`.
pub(crate) fn has_path(text: &str, path: &str) -> bool {
    let segs = segments(path);
    find(text, &segs).is_some_and(|(depth, _)| depth == segs.len())
}

/// Builds the error for `path`, located in the source that holds the most of it.
pub(crate) fn locate_path(sources: &[SourceFile], path: &str, message: String) -> ConfigError {
    let segs = segments(path);
    let mut best: Option<(usize, usize, &SourceFile)> = None;
    for source in sources {
        if let Some((depth, offset)) = find(&source.text, &segs)
            && best.is_none_or(|(d, _, _)| depth > d)
        {
            best = Some((depth, offset, source));
        }
    }
    let field = (!path.is_empty()).then(|| path.to_owned());
    match best {
        Some((_, offset, source)) => {
            let (line, column) = line_column(&source.text, offset);
            ConfigError {
                file: source.path.clone(),
                line: Some(line),
                column: Some(column),
                field,
                message,
                suggestion: None,
            }
        }
        None => ConfigError {
            field,
            ..ConfigError::file(&sources[0].path, message)
        },
    }
}

/// Locates a module's complaint.
pub(crate) fn locate_invalid(sources: &[SourceFile], invalid: &InvalidConfig) -> ConfigError {
    let mut error = locate_path(sources, &invalid.path, invalid.message.clone());
    if let Some(meant) = &invalid.suggestion {
        error.suggestion = Some(meant.clone());
    } else if let Some(name) = invalid.message.split('`').nth(1) {
        error.suggestion = did_you_mean(name, invalid.candidates.iter().map(String::as_str));
    }
    error
}

/// Locates a deserialization error (unknown key, wrong type, missing field).
pub(crate) fn locate_serde(
    sources: &[SourceFile],
    error: &serde_path_to_error::Error<toml::de::Error>,
) -> ConfigError {
    let mut path = error.path().to_string();
    if path == "." {
        path.clear();
    }
    let message = error.inner().message().trim().to_owned();
    // "unknown field `x`, expected one of `a`, `b`": the path names the table; add the key.
    let mut suggestion = None;
    if let Some(rest) = message.strip_prefix("unknown field `")
        && let Some((field, expected)) = rest.split_once('`')
    {
        // Depending on the deserializer, the path may already end with the unknown key.
        if path.is_empty() {
            path = field.to_owned();
        } else if path.rsplit('.').next() != Some(field) {
            path = format!("{path}.{field}");
        }
        let candidates: Vec<&str> = expected.split('`').skip(1).step_by(2).collect();
        suggestion = did_you_mean(field, candidates);
    }
    if let Some(rest) = message.strip_prefix("unknown variant `")
        && let Some((variant, expected)) = rest.split_once('`')
    {
        let candidates: Vec<&str> = expected.split('`').skip(1).step_by(2).collect();
        suggestion = did_you_mean(variant, candidates);
    }
    // "missing field `x`": locate the table that lacks it, but name the field.
    let mut field = None;
    if let Some(rest) = message.strip_prefix("missing field `")
        && let Some((missing, _)) = rest.split_once('`')
    {
        field = Some(if path.is_empty() {
            missing.to_owned()
        } else {
            format!("{path}.{missing}")
        });
    }
    let mut located = locate_path(sources, &path, message);
    if field.is_some() {
        located.field = field;
        // A field missing from the top level: its table is the whole file.
        if located.line.is_none() {
            (located.line, located.column) = (Some(1), Some(1));
        }
    }
    located.suggestion = suggestion;
    located
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_split_into_keys_and_indices() {
        assert_eq!(
            segments("robot.sensor[2].name"),
            [
                Segment::Key("robot".into()),
                Segment::Key("sensor".into()),
                Segment::Index(2),
                Segment::Key("name".into())
            ]
        );
    }

    #[test]
    fn a_quoted_key_with_dots_is_one_segment() {
        assert_eq!(
            segments("event[1].set.\"box.*.mass\""),
            [
                Segment::Key("event".into()),
                Segment::Index(1),
                Segment::Key("set".into()),
                Segment::Key("box.*.mass".into())
            ]
        );
        let text = "[[event]]\nat = { trial = 3 }\nset = { \"robot.turn_gain\" = -1,\n  \"box.*.mas\" = 1 }\n";
        let (depth, offset) = find(text, &segments("event[0].set.\"box.*.mas\"")).unwrap();
        assert_eq!((depth, line_column(text, offset)), (4, (4, 3)));
    }

    #[test]
    fn finds_the_line_of_a_nested_key_and_an_array_element() {
        let text = "a = 1\n[sms]\ngamma = 0.9\n[[sms.rule]]\nx = 1\n[[sms.rule]]\nx = 2\n";
        let (depth, offset) = find(text, &segments("sms.gamma")).unwrap();
        assert_eq!((depth, line_column(text, offset).0), (2, 3));
        let (depth, offset) = find(text, &segments("sms.rule[1].x")).unwrap();
        assert_eq!((depth, line_column(text, offset).0), (4, 7));
        let (depth, _) = find(text, &segments("sms.nope")).unwrap();
        assert_eq!(depth, 1);
    }
}
