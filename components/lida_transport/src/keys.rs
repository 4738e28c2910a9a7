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

/// Whether `id` may be used as a run id or component name: non-empty, no `/`, `*`, `$`,
/// `?`, `#`, `@` (characters with meaning in key expressions).
pub fn valid_chunk(id: &str) -> bool {
    !id.is_empty() && !id.contains(['/', '*', '$', '?', '#', '@', ' '])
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
}
