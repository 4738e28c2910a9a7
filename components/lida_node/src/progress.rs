//! What a lockstep run waits for. Each built-in node answers a query on its `@progress` key
//! with the inputs it awaits and the stamp due on each; when the launcher sees no cycle
//! progress for the stall timeout it asks every node and names which components have not
//! published which port for which stamp (an external answers nothing: the built-ins waiting
//! on it name it). Asked only then: nothing on the cycle's path.

use lida_transport::{TransportError, keys};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::time::Duration;
use zenoh::{Session, Wait};

/// One input a component awaits: its source and the stamp due there.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Awaited {
    /// The source, `<component>/<port>`.
    pub from: String,
    /// The stamp's trial (counted from 0, as stamps are).
    pub trial: u32,
    /// The stamp's step.
    pub step: u32,
}

/// A component's answer: what it awaits now.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Progress {
    /// The component.
    pub component: String,
    /// The inputs it awaits (empty: it awaits nothing, or has not started).
    pub awaits: Vec<Awaited>,
}

/// Declares `component`'s `@progress` queryable; `awaits` says what it awaits at the time of
/// a query.
pub(crate) fn serve(
    session: &Session,
    run: &str,
    component: &str,
    awaits: impl Fn() -> Vec<Awaited> + Send + Sync + 'static,
) -> Result<zenoh::query::Queryable<()>, TransportError> {
    let key = keys::progress(run, component);
    let (reply_key, component) = (key.clone(), component.to_owned());
    session
        .declare_queryable(&key)
        .callback(move |query| {
            let progress = Progress {
                component: component.clone(),
                awaits: awaits(),
            };
            let payload = lida_transport::encode(&progress);
            if let Err(e) = query.reply(&reply_key, payload).wait() {
                tracing::debug!("progress reply failed: {e}");
            }
        })
        .wait()
        .map_err(|e| TransportError::declare("queryable", &key, e))
}

/// Asks every component of `run` what it awaits (waiting up to `timeout` for the answers).
pub fn ask(session: &Session, run: &str, timeout: Duration) -> Vec<Progress> {
    let key = keys::progress_all(run);
    let Ok(replies) = session.get(key.as_str()).timeout(timeout).wait() else {
        return Vec::new();
    };
    let mut answers = Vec::new();
    while let Ok(reply) = replies.recv() {
        if let Ok(sample) = reply.result()
            && let Ok(p) = lida_transport::decode::<Progress>(&key, &sample.payload().to_bytes())
        {
            answers.push(p);
        }
    }
    answers
}

/// What the answers say is missing: "`<source>` for trial T step S (awaited by `a`, `b`)" per
/// (source, stamp), then the components in `components` that gave no answer.
pub fn describe(answers: &[Progress], components: &[&str]) -> String {
    let mut missing: BTreeMap<(u32, u32, &str), Vec<&str>> = BTreeMap::new();
    for answer in answers {
        for a in &answer.awaits {
            missing
                .entry((a.trial, a.step, a.from.as_str()))
                .or_default()
                .push(answer.component.as_str());
        }
    }
    let mut parts: Vec<String> = missing
        .iter()
        .map(|((trial, step, from), by)| {
            let by: Vec<String> = by.iter().map(|c| format!("`{c}`")).collect();
            format!(
                "`{from}` not published for trial {trial} step {step} (awaited by {})",
                by.join(", ")
            )
        })
        .collect();
    let silent: Vec<String> = components
        .iter()
        .filter(|c| !answers.iter().any(|a| a.component == **c))
        .map(|c| format!("`{c}`"))
        .collect();
    if !silent.is_empty() {
        parts.push(format!(
            "no answer from {} (external components do not answer)",
            silent.join(", ")
        ));
    }
    if parts.is_empty() {
        parts.push("every component answered and none awaits an input".into());
    }
    parts.join("; ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_each_missing_port_and_stamp_once_and_the_silent() {
        let awaits = |from: &str| Awaited {
            from: from.into(),
            trial: 0,
            step: 3,
        };
        let answers = [
            Progress {
                component: "global_workspace".into(),
                awaits: vec![awaits("attention/coalition")],
            },
            Progress {
                component: "procedural_memory".into(),
                awaits: vec![awaits("global_workspace/broadcast")],
            },
            Progress {
                component: "sms".into(),
                awaits: vec![awaits("global_workspace/broadcast")],
            },
        ];
        let names = ["global_workspace", "procedural_memory", "sms", "attention"];
        let text = describe(&answers, &names);
        assert_eq!(
            text,
            "`attention/coalition` not published for trial 0 step 3 (awaited by \
             `global_workspace`); `global_workspace/broadcast` not published for trial 0 step 3 \
             (awaited by `procedural_memory`, `sms`); no answer from `attention` (external \
             components do not answer)"
        );
        assert_eq!(
            describe(&[], &[]),
            "every component answered and none awaits an input"
        );
    }
}
