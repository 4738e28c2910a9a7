//! `remote`: β from another process. The SMS sends each update's context as JSON to the
//! server of the FSM and uses the `{"beta": x}` it replies (optionally with `n` and `s`, the
//! memory β was computed from, and `policy`, the rule's name, for the trace: a server of the
//! paper's rule that says `"policy": "dynamic"` gives the built-in's trace byte for byte; one
//! that names no rule is traced as `remote`). The transport is not this crate's: a
//! [`PolicyServer`] (Zenoh queries on `lida/<run>/policy/<fsm>`, in `lida_node`) is plugged
//! in with [`PolicyRegistry::connect_remote`](super::PolicyRegistry::connect_remote).
//!
//! No answer within `timeout_ms`, or no server at all, is an error that stops the run: a
//! remote policy never falls back to a default.

use super::{LearningRatePolicy, ParamSpec, PolicyFailure, PolicyInfo, Range, Rate, UpdateContext};
use lida_core::InvalidConfig;
use lida_core::config::LearningRateConfig;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Debug;
use std::sync::Arc;
use std::time::Duration;

/// The description of `remote` (any other numeric params are forwarded to the server).
pub const INFO: PolicyInfo = PolicyInfo {
    name: "remote",
    rule: "β = the reply {\"beta\": x} of the policy server queried at lida/<run>/policy/<fsm> \
           with the update's context as JSON; every other param reaches it as params",
    source: "your own server, an external component of the graph \
             (e.g. tools/policies/dynamic_policy.py)",
    scoped: false,
    params: &[ParamSpec {
        name: "timeout_ms",
        default: Some(2000.0),
        range: Range::Integer(1, 3_600_000),
        doc: "how long to wait for each reply, in ms (no reply: the run stops)",
    }],
};

/// How a remote policy reaches its server.
pub trait PolicyServer: Send + Sync + Debug {
    /// Sends `query` (the context, JSON) to the server of `fsm`; its reply, or why none came
    /// within `timeout`.
    fn ask(&self, fsm: &str, query: Vec<u8>, timeout: Duration) -> Result<Vec<u8>, String>;
}

/// The query: the update's context with the forwarded params.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RemoteQuery {
    /// The learning FSM.
    pub fsm: String,
    /// Its state when the command was chosen.
    pub state: u64,
    /// The command's name.
    pub command: String,
    /// The entry (state × commands + command).
    pub entry: u64,
    /// Immediate reward r.
    pub reward: f64,
    /// Q(x, m) before the update.
    pub q_before: f64,
    /// The largest Q of the next state.
    pub max_next_q: f64,
    /// Discount γ.
    pub gamma: f64,
    /// The error δ.
    pub delta: f64,
    /// The FSM's errors before this one.
    pub n: u64,
    /// The FSM's sign switches before this error.
    pub s: u64,
    /// The entry's errors before this one.
    pub entry_n: u64,
    /// The entry's sign switches before this error.
    pub entry_s: u64,
    /// Earlier updates of the entry.
    pub visits: u64,
    /// Trial of the update.
    pub trial: u32,
    /// Step of the rewarded command.
    pub step: u32,
    /// The weight's input (1 in the tabular SMS; see `UpdateContext::x`).
    #[serde(default = "one")]
    pub x: f64,
    /// ‖x‖² of the example (1 in the tabular SMS).
    #[serde(default = "one")]
    pub x_norm_sq: f64,
    /// The config's params other than `timeout_ms`.
    pub params: BTreeMap<String, f64>,
}

fn one() -> f64 {
    1.0
}

/// The reply: β, optionally the memory it came from, or the server's error.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RemoteReply {
    /// β.
    #[serde(default)]
    pub beta: Option<f64>,
    /// Errors in the memory β came from (default: the FSM's).
    #[serde(default)]
    pub n: Option<f64>,
    /// Sign switches in that memory (default: the FSM's).
    #[serde(default)]
    pub s: Option<f64>,
    /// The name of the rule β came from, for the trace (default: `remote`).
    #[serde(default)]
    pub policy: Option<String>,
    /// The server could not give β, and says why.
    #[serde(default)]
    pub error: Option<String>,
}

/// A remote policy: where to ask, how long to wait, what to forward.
#[derive(Debug)]
pub struct Remote {
    server: Option<Arc<dyn PolicyServer>>,
    timeout: Duration,
    params: BTreeMap<String, f64>,
    /// The rule the last reply named (none: `remote`).
    rule: Option<String>,
}

impl Remote {
    /// Builds it from its config, asking `server` (none: every update fails, saying so).
    pub fn build(
        config: &LearningRateConfig,
        server: Option<Arc<dyn PolicyServer>>,
    ) -> Result<Box<dyn LearningRatePolicy>, InvalidConfig> {
        if config.scope.is_some() {
            return Err(InvalidConfig::new(
                "scope",
                "a remote policy's memory is its server's",
            ));
        }
        let mut params = BTreeMap::new();
        let mut timeout_ms = INFO.params[0].default.unwrap_or(2000.0);
        for (name, &value) in &config.params {
            if name == "timeout_ms" {
                if !INFO.params[0].range.contains(value) {
                    let message = format!("must be {}, got {value}", INFO.params[0].range);
                    return Err(InvalidConfig::new("params.timeout_ms", message));
                }
                timeout_ms = value;
            } else if value.is_finite() {
                params.insert(name.clone(), value);
            } else {
                let message = format!("must be a finite number, got {value}");
                return Err(InvalidConfig::new(format!("params.{name}"), message));
            }
        }
        super::params::no_script_fields(INFO.name, config)?;
        Ok(Box::new(Self {
            server,
            timeout: Duration::from_millis(timeout_ms as u64),
            params,
            rule: None,
        }))
    }

    fn query(&self, ctx: &UpdateContext<'_>) -> RemoteQuery {
        RemoteQuery {
            fsm: ctx.fsm.to_owned(),
            state: ctx.state,
            command: ctx.command.to_owned(),
            entry: ctx.entry,
            reward: ctx.reward,
            q_before: ctx.q_before,
            max_next_q: ctx.max_next_q,
            gamma: ctx.gamma,
            delta: ctx.delta,
            n: ctx.fsm_memory.n,
            s: ctx.fsm_memory.s,
            entry_n: ctx.entry_memory.n,
            entry_s: ctx.entry_memory.s,
            visits: ctx.visits,
            trial: ctx.trial,
            step: ctx.step,
            x: ctx.x,
            x_norm_sq: ctx.x_norm_sq,
            params: self.params.clone(),
        }
    }
}

impl LearningRatePolicy for Remote {
    fn name(&self) -> &str {
        self.rule.as_deref().unwrap_or(INFO.name)
    }

    fn rate(&mut self, ctx: &UpdateContext<'_>) -> Result<Rate, PolicyFailure> {
        self.rule = None;
        let Some(server) = &self.server else {
            return Err(PolicyFailure::new(
                "no policy server is connected: a remote policy runs only on the bus, with its \
                 server an external component of the graph (lida run --graph G.toml)",
            ));
        };
        let query = serde_json::to_vec(&self.query(ctx))
            .map_err(|e| PolicyFailure::new(format!("encoding the query: {e}")))?;
        let reply = server
            .ask(ctx.fsm, query, self.timeout)
            .map_err(PolicyFailure::new)?;
        let reply: RemoteReply = serde_json::from_slice(&reply).map_err(|e| {
            let text = String::from_utf8_lossy(&reply);
            PolicyFailure::new(format!(
                "the server's reply {text:?} is not {{\"beta\": x}}: {e}"
            ))
        })?;
        if let Some(error) = reply.error {
            return Err(PolicyFailure::new(format!("the server says: {error}")));
        }
        let beta = reply
            .beta
            .ok_or_else(|| PolicyFailure::new("the server's reply has no `beta`"))?;
        self.rule = reply.policy.map(rule_name).transpose()?;
        let fsm = Rate::with_fsm_memory(beta, ctx);
        Ok(Rate {
            beta,
            n: reply.n.unwrap_or(fsm.n),
            s: reply.s.unwrap_or(fsm.s),
        })
    }

    fn snapshot(&self) -> Result<serde_json::Value, serde_json::Error> {
        Ok(serde_json::Value::Null)
    }

    fn restore(&mut self, _: serde_json::Value) -> Result<(), serde_json::Error> {
        Ok(())
    }
}

/// A rule's name as a reply gave it, if it is one: 1–64 letters, digits, `_`, `-`, `.`, `:`
/// or `/` (the built-ins' names and `script:<file>` are).
fn rule_name(name: String) -> Result<String, PolicyFailure> {
    let fits = |c: char| c.is_ascii_alphanumeric() || "_-.:/".contains(c);
    if (1..=64).contains(&name.len()) && name.chars().all(fits) {
        Ok(name)
    } else {
        Err(PolicyFailure::new(format!(
            "the server's reply names its rule {name:?}: `policy` must be 1–64 letters, \
             digits, `_`, `-`, `.`, `:` or `/`"
        )))
    }
}

#[cfg(test)]
mod tests {
    use super::super::testing::*;
    use super::*;

    /// A server in this process: replies β = δ/10, or nothing.
    #[derive(Debug)]
    struct Tenth(bool);

    impl PolicyServer for Tenth {
        fn ask(&self, fsm: &str, query: Vec<u8>, timeout: Duration) -> Result<Vec<u8>, String> {
            if !self.0 {
                return Err(format!("no reply from {fsm} within {timeout:?}"));
            }
            let q: RemoteQuery = serde_json::from_slice(&query).unwrap();
            assert_eq!(q.params.get("theta"), Some(&2.0));
            Ok(format!("{{\"beta\": {}}}", q.delta / 10.0).into_bytes())
        }
    }

    #[test]
    fn asks_the_server_and_fails_without_one() {
        let c = config("remote", None, &[("timeout_ms", 50.0), ("theta", 2.0)]);
        let mut p = Remote::build(&c, Some(Arc::new(Tenth(true)))).unwrap();
        assert_close(&betas(p.as_mut(), &[(0, 1.0), (1, 5.0)]), &[0.1, 0.5]);
        let mut q = Remote::build(&c, Some(Arc::new(Tenth(false)))).unwrap();
        assert!(q.rate(&ctx(0, 1.0, 0)).unwrap_err().0.contains("50ms"));
        let mut r = Remote::build(&c, None).unwrap();
        assert!(
            r.rate(&ctx(0, 1.0, 0))
                .unwrap_err()
                .0
                .contains("no policy server")
        );
        let bad = config("remote", None, &[("timeout_ms", 0.5)]);
        assert_eq!(
            Remote::build(&bad, None).unwrap_err().path,
            "params.timeout_ms"
        );
    }

    /// A server that replies `reply` to every query.
    #[derive(Debug)]
    struct Says(&'static str);

    impl PolicyServer for Says {
        fn ask(&self, _: &str, _: Vec<u8>, _: Duration) -> Result<Vec<u8>, String> {
            Ok(self.0.as_bytes().to_vec())
        }
    }

    #[test]
    fn the_trace_names_the_rule_the_server_names_else_remote() {
        let c = config("remote", None, &[]);
        let named = |reply| {
            let mut p = Remote::build(&c, Some(Arc::new(Says(reply)))).unwrap();
            p.rate(&ctx(0, 1.0, 0)).map(|_| p.name().to_owned())
        };
        assert_eq!(named(r#"{"beta": 0.5}"#).unwrap(), "remote");
        assert_eq!(
            named(r#"{"beta": 0.5, "policy": "dynamic"}"#).unwrap(),
            "dynamic"
        );
        let e = named(r#"{"beta": 0.5, "policy": "two words"}"#).unwrap_err();
        assert!(
            e.0.contains("\"two words\"") && e.0.contains("`policy`"),
            "{}",
            e.0
        );
        // A failed reply leaves no name of an earlier one behind.
        let mut p = Remote::build(&c, Some(Arc::new(Says(r#"{"error": "x"}"#)))).unwrap();
        assert!(p.rate(&ctx(0, 1.0, 0)).is_err());
        assert_eq!(p.name(), "remote");
    }
}
