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

/// `lida/<run>/<component>/@progress`: what a component awaits (asked when a run stalls).
pub fn progress(run: &str, component: &str) -> String {
    format!("{ROOT}/{run}/{component}/@progress")
}

/// `lida/<run>/*/@progress`: every component's [`progress`] queryable.
pub fn progress_all(run: &str) -> String {
    format!("{ROOT}/{run}/*/@progress")
}

/// `lida/<run>/<component>/@failure`: why a component failed, said before it goes (its
/// liveliness token alone cannot say why). Not matched by `lida/<run>/**`: recorders skip it.
pub fn failure(run: &str, component: &str) -> String {
    format!("{ROOT}/{run}/{component}/@failure")
}

/// `lida/<run>/*/@failure`: every component's [`failure`].
pub fn failure_all(run: &str) -> String {
    format!("{ROOT}/{run}/*/@failure")
}

/// `lida/<run>/**`: everything of a run.
pub fn run_all(run: &str) -> String {
    format!("{ROOT}/{run}/**")
}

/// `lida/*/alive/*`: every component of every run (for `lida graph` and `lida topic`).
pub const ALL_ALIVE: &str = "lida/*/alive/*";

/// The chunk after [`ROOT`] of every key of sweep workers (`lida sweep --workers`, `lida
/// worker`): it stands where a run id stands, and `lida/sweep/alive/*` is never declared, so
/// workers never show as a run's components.
pub const SWEEP: &str = "sweep";

/// `lida/sweep/worker/<worker>/<slots>`: a sweep worker's liveliness token, naming the worker
/// and how many runs it takes at once. `worker` obeys [`check_run_id`].
pub fn worker_alive(worker: &str, slots: usize) -> String {
    format!("{ROOT}/{SWEEP}/worker/{worker}/{slots}")
}

/// `lida/sweep/worker/*/*`: every sweep worker's liveliness token.
pub const ALL_WORKERS: &str = "lida/sweep/worker/*/*";

/// The worker and its slots that a key of [`worker_alive`] names.
pub fn parse_worker_alive(key: &str) -> Option<(&str, usize)> {
    let rest = key.strip_prefix(ROOT)?.strip_prefix('/')?;
    let rest = rest.strip_prefix(SWEEP)?.strip_prefix("/worker/")?;
    let (worker, slots) = rest.split_once('/')?;
    let slots = slots.parse().ok().filter(|&s| s > 0)?;
    valid_chunk(worker).then_some((worker, slots))
}

/// `lida/sweep/job/<worker>`: the runs handed to one worker (each worker its own key, so a
/// job reaches exactly one).
pub fn worker_jobs(worker: &str) -> String {
    format!("{ROOT}/{SWEEP}/job/{worker}")
}

/// `lida/sweep/result/<sweep>`: the workers' replies to one sweep (each `lida sweep
/// --workers` its own id, obeying [`check_run_id`]).
pub fn sweep_results(sweep: &str) -> String {
    format!("{ROOT}/{SWEEP}/result/{sweep}")
}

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
    fn a_workers_token_names_it_and_its_slots() {
        let key = worker_alive("host-12", 2);
        assert_eq!(key, "lida/sweep/worker/host-12/2");
        assert_eq!(parse_worker_alive(&key), Some(("host-12", 2)));
        for bad in [
            "lida/sweep/worker/host-12/0",
            "lida/sweep/worker/host-12/x",
            "lida/sweep/worker/host-12",
            "lida/r1/alive/sms",
        ] {
            assert_eq!(parse_worker_alive(bad), None, "{bad}");
        }
        assert_eq!(worker_jobs("w"), "lida/sweep/job/w");
        assert_eq!(sweep_results("s1"), "lida/sweep/result/s1");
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
