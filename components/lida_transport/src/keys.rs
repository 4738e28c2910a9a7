//! Key expressions of a run. A run id namespaces everything: two runs never hear each other.

/// The root of every key.
pub const ROOT: &str = "lida";

/// `lida/<run>/<component>/<port>`: a data port.
pub fn data(run: &str, component: &str, port: &str) -> String {
    format!("{ROOT}/{run}/{component}/{port}")
}

/// `lida/<run>/alive/<component>`: a component's liveliness token.
pub fn alive(run: &str, component: &str) -> String {
    format!("{ROOT}/{run}/alive/{component}")
}

/// `lida/<run>/alive/*`: every liveliness token of a run.
pub fn alive_all(run: &str) -> String {
    format!("{ROOT}/{run}/alive/*")
}

/// `lida/<run>/<component>/@describe`: a component's introspection queryable.
pub fn describe(run: &str, component: &str) -> String {
    format!("{ROOT}/{run}/{component}/@describe")
}

/// `lida/<run>/**`: everything of a run.
pub fn run_all(run: &str) -> String {
    format!("{ROOT}/{run}/**")
}

/// `lida/*/alive/*`: every component of every run (for `lida graph` and `lida topic`).
pub const ALL_ALIVE: &str = "lida/*/alive/*";

/// Splits `lida/<run>/<component>/<port...>` into its parts.
pub fn parse(key: &str) -> Option<(&str, &str, &str)> {
    let rest = key.strip_prefix(ROOT)?.strip_prefix('/')?;
    let (run, rest) = rest.split_once('/')?;
    let (component, port) = rest.split_once('/')?;
    Some((run, component, port))
}

/// The component a liveliness key `lida/<run>/alive/<component>` names.
pub fn component_of_alive(key: &str) -> &str {
    key.rsplit('/').next().unwrap_or_default()
}

/// Longest run id accepted, in bytes: the longest iceoryx2 service name of a run
/// (`lida/<run>/<component>/<port>`) must fit iceoryx2's 255 characters.
pub const MAX_RUN_ID_LEN: usize = 200;

/// Characters a run id may not contain, besides spaces and anything that is not printable
/// ASCII: `/` separates the chunks of a key and the parts of a service name, `*` and `$` are
/// wildcards in key expressions, `?` and `#` are forbidden in them, and `@` starts Zenoh's
/// verbatim chunks.
pub const RUN_ID_FORBIDDEN: [char; 6] = ['/', '*', '$', '?', '#', '@'];

/// A run id that cannot name a run's keys and iceoryx2 services.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("invalid run id {run_id:?}: {reason}")]
pub struct InvalidRunId {
    /// The rejected run id.
    pub run_id: String,
    /// Why it was rejected.
    pub reason: String,
}

/// The one rule for run ids, on Zenoh and on iceoryx2 alike: non-empty, at most
/// [`MAX_RUN_ID_LEN`] bytes, printable ASCII without spaces and without any of
/// [`RUN_ID_FORBIDDEN`] (`/ * $ ? # @`).
pub fn check_run_id(run_id: &str) -> Result<(), InvalidRunId> {
    let reject = |reason: String| {
        Err(InvalidRunId {
            run_id: run_id.to_owned(),
            reason,
        })
    };
    if run_id.is_empty() {
        return reject("it is empty".into());
    }
    if run_id.len() > MAX_RUN_ID_LEN {
        return reject(format!(
            "it is {} bytes long, at most {MAX_RUN_ID_LEN} are allowed",
            run_id.len()
        ));
    }
    if let Some(c) = run_id
        .chars()
        .find(|&c| !c.is_ascii_graphic() || RUN_ID_FORBIDDEN.contains(&c))
    {
        return reject(format!(
            "it contains {c:?}; only printable ASCII without spaces or / * $ ? # @ is allowed"
        ));
    }
    Ok(())
}

/// Whether `id` may be used as a run id: [`check_run_id`] without the reason.
pub fn valid_chunk(id: &str) -> bool {
    check_run_id(id).is_ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_are_namespaced_by_run() {
        assert_eq!(data("r1", "pam", "percept"), "lida/r1/pam/percept");
        assert_eq!(alive("r1", "sms"), "lida/r1/alive/sms");
        assert_eq!(parse("lida/r1/sms/output"), Some(("r1", "sms", "output")));
        assert_eq!(parse("other/r1/sms/output"), None);
        assert!(valid_chunk("run-42") && !valid_chunk("a/b") && !valid_chunk(""));
    }

    #[test]
    fn one_rule_for_run_ids() {
        for good in [
            "run-1_2.3",
            "r123-1f2e",
            "a:b=c+d~e%f",
            &"x".repeat(MAX_RUN_ID_LEN),
        ] {
            assert_eq!(check_run_id(good), Ok(()), "{good:?}");
        }
        let reason = |id: &str| check_run_id(id).unwrap_err().reason;
        assert_eq!(reason(""), "it is empty");
        assert!(reason(&"x".repeat(MAX_RUN_ID_LEN + 1)).contains("201 bytes"));
        for (bad, c) in [
            ("a/b", "'/'"),
            ("a*", "'*'"),
            ("$x", "'$'"),
            ("q?", "'?'"),
            ("h#", "'#'"),
            ("@v", "'@'"),
            ("a b", "' '"),
            ("tab\t", "'\\t'"),
            ("é", "'é'"),
            ("nul\0", "'\\0'"),
        ] {
            let r = reason(bad);
            assert!(r.contains(c), "{bad:?}: {r}");
        }
        let err = check_run_id("a/b").unwrap_err();
        assert_eq!(
            err.to_string(),
            format!("invalid run id \"a/b\": {}", err.reason)
        );
    }
}
