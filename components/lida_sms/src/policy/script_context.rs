//! The `ctx` a script's `fn beta(ctx)` sees: a Rhai custom type with one getter per field of
//! the update's context, and `ctx.params`, the config's params (read-only, by name:
//! `ctx.params.theta`, `ctx.params["theta"]`, `"theta" in ctx.params`; a missing one is `()`, so
//! `ctx.params.theta ?? 1.0` gives a default). A custom type, not an object map: a map would
//! be built key by key at every update, which costs a script more than its rule.

use super::UpdateContext;
use rhai::{Dynamic, Engine, FLOAT, INT, ImmutableString, Map};
use std::sync::Arc;

/// The fields of one update, as a script reads them.
#[derive(Clone, Debug)]
pub(super) struct ScriptContext {
    fsm: ImmutableString,
    command: ImmutableString,
    ints: [INT; 5],
    floats: [FLOAT; 11],
    params: ScriptParams,
}

/// The config's params, shared by every call.
#[derive(Clone, Debug)]
pub(super) struct ScriptParams(pub(super) Arc<Map>);

pub(super) const INTS: [&str; 5] = ["state", "entry", "visits", "trial", "step"];
pub(super) const FLOATS: [&str; 11] = [
    "reward",
    "q_before",
    "max_next_q",
    "gamma",
    "delta",
    "n",
    "s",
    "entry_n",
    "entry_s",
    "x",
    "x_norm_sq",
];

impl ScriptContext {
    /// The script's view of `ctx`; `fsm` and `command` are the interned names.
    pub(super) fn new(
        ctx: &UpdateContext<'_>,
        fsm: ImmutableString,
        command: ImmutableString,
        params: &ScriptParams,
    ) -> Self {
        Self {
            fsm,
            command,
            ints: [
                ctx.state as INT,
                ctx.entry as INT,
                ctx.visits as INT,
                INT::from(ctx.trial),
                INT::from(ctx.step),
            ],
            floats: [
                ctx.reward,
                ctx.q_before,
                ctx.max_next_q,
                ctx.gamma,
                ctx.delta,
                ctx.fsm_memory.n as FLOAT,
                ctx.fsm_memory.s as FLOAT,
                ctx.entry_memory.n as FLOAT,
                ctx.entry_memory.s as FLOAT,
                ctx.x,
                ctx.x_norm_sq,
            ],
            params: params.clone(),
        }
    }
}

/// Registers the types and their getters with `engine`.
pub(super) fn register(engine: &mut Engine) {
    engine.register_type_with_name::<ScriptContext>("Context");
    engine.register_type_with_name::<ScriptParams>("Params");
    engine.register_get("fsm", |c: &mut ScriptContext| c.fsm.clone());
    engine.register_get("command", |c: &mut ScriptContext| c.command.clone());
    engine.register_get("params", |c: &mut ScriptContext| c.params.clone());
    for (i, name) in INTS.iter().enumerate() {
        engine.register_get(name, move |c: &mut ScriptContext| c.ints[i]);
    }
    for (i, name) in FLOATS.iter().enumerate() {
        engine.register_get(name, move |c: &mut ScriptContext| c.floats[i]);
    }
    engine.register_indexer_get(|p: &mut ScriptParams, name: &str| {
        p.0.get(name).cloned().unwrap_or(Dynamic::UNIT)
    });
    engine.register_fn("contains", |p: &mut ScriptParams, name: &str| {
        p.0.contains_key(name)
    });
    engine.register_fn("to_string", |c: &mut ScriptContext| c.describe());
    engine.register_fn("to_debug", |c: &mut ScriptContext| c.describe());
}

impl ScriptContext {
    fn describe(&self) -> String {
        let mut parts = vec![format!("fsm: {:?}", self.fsm.as_str())];
        parts.push(format!("command: {:?}", self.command.as_str()));
        parts.extend(INTS.iter().zip(self.ints).map(|(n, v)| format!("{n}: {v}")));
        parts.extend(
            FLOATS
                .iter()
                .zip(self.floats)
                .map(|(n, v)| format!("{n}: {v:?}")),
        );
        parts.push(format!("params: {:?}", self.params.0));
        format!("#{{{}}}", parts.join(", "))
    }
}
