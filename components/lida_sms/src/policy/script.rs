//! `script`: a learning-rate policy written in Rhai (<https://rhai.rs>), with no rebuild.
//!
//! The script defines `fn beta(ctx)`, which returns β (a number) or a map `#{beta, n, s}` (β
//! and the memory it was computed from, for the trace; without `n` and `s` the trace records
//! the FSM's errors database). `ctx` carries the update's context (see [`context`]) and
//! `ctx.params`, the config's `params`. `this` is the policy's state for its scope (one per
//! FSM, or one per Q entry with `scope = "entry"`): an object map that persists across calls
//! and trials, starting as the result of the script's `fn init()` (`#{}` without one).
//!
//! The script is compiled once, when the policy is built; each call may take at most
//! `max_operations` operations (default [`DEFAULT_MAX_OPERATIONS`]). Rhai has no random
//! numbers and, built with `no_time`, no clock: a script is as deterministic as a built-in.

use super::script_context::{self, ScriptContext, ScriptParams};
use super::{Entries, LearningRatePolicy, PolicyFailure, PolicyInfo, Rate, UpdateContext};
use lida_core::InvalidConfig;
use lida_core::config::{LearningRateConfig, Scope};
use rhai::{
    AST, CallFnOptions, Dynamic, Engine, FLOAT, INT, ImmutableString, Map, Scope as RhaiScope,
};
use std::fmt;

/// The description of `script` (its parameters are the script's own).
pub const INFO: PolicyInfo = PolicyInfo {
    name: "script",
    rule: "β = fn beta(ctx) of a Rhai script; `this` is its state (fn init(), or #{}); \
           any numeric params reach it as ctx.params",
    source: "your own rule: script = \"policies/my_rule.rhai\" (relative to the agent file), \
             max_operations per call (default 100000)",
    scoped: true,
    params: &[],
};

/// Operations one call may take unless the config says otherwise.
pub const DEFAULT_MAX_OPERATIONS: u64 = 100_000;

/// A syntax error in a script, where the parser found it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ScriptSyntaxError {
    /// 1-based line, where known.
    pub line: Option<usize>,
    /// 1-based column, where known.
    pub column: Option<usize>,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for ScriptSyntaxError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let (Some(line), Some(column)) = (self.line, self.column) {
            write!(f, "{line}:{column}: ")?;
        }
        f.write_str(&self.message)
    }
}

/// The engine every script runs in: the standard library, no `eval`, bounded sizes, `print`
/// to stderr, and IEEE comparisons of numbers.
fn engine(max_operations: u64) -> Engine {
    let mut engine = Engine::new();
    exact_comparisons(&mut engine);
    script_context::register(&mut engine);
    engine.set_max_operations(max_operations);
    engine.set_max_call_levels(64);
    engine.set_max_expr_depths(64, 64);
    engine.set_max_string_size(1 << 16);
    engine.set_max_array_size(1 << 16);
    engine.set_max_map_size(1 << 16);
    engine.disable_symbol("eval");
    engine.on_print(|s| eprintln!("[script] {s}"));
    engine.on_debug(|s, _, pos| eprintln!("[script] {pos}: {s}"));
    engine
}

/// Makes `==`, `!=`, `<`, `<=`, `>`, `>=` on numbers exact, as in Rust and Python. Rhai's own
/// compare floats within a relative ε (so `5.6e-17 != 0.0` is false there), which would make
/// a script's rule differ from the same rule written anywhere else. Registered operators take
/// precedence over the built-in ones only with fast operators off.
fn exact_comparisons(engine: &mut Engine) {
    engine.set_fast_operators(false);
    macro_rules! compare {
        ($($op:tt),*) => {$(
            engine.register_fn(stringify!($op), |x: FLOAT, y: FLOAT| x $op y);
            engine.register_fn(stringify!($op), |x: INT, y: FLOAT| (x as FLOAT) $op y);
            engine.register_fn(stringify!($op), |x: FLOAT, y: INT| x $op (y as FLOAT));
        )*};
    }
    compare!(==, !=, <, <=, >, >=);
}

/// Compiles `source` and checks that it defines `fn beta(ctx)` (and `fn init()` takes no
/// argument, if given).
pub fn compile(source: &str) -> Result<AST, ScriptSyntaxError> {
    let ast = engine(DEFAULT_MAX_OPERATIONS)
        .compile(source)
        .map_err(|e| ScriptSyntaxError {
            line: e.position().line(),
            column: e.position().position(),
            message: format!("syntax error: {}", e.err_type()),
        })?;
    let arity = |name: &str| {
        ast.iter_functions()
            .filter(|f| f.name == name)
            .map(|f| f.params.len())
            .collect::<Vec<_>>()
    };
    let missing = |message: &str| ScriptSyntaxError {
        line: None,
        column: None,
        message: message.to_owned(),
    };
    if !arity("beta").contains(&1) {
        return Err(missing(
            "the script defines no `fn beta(ctx)` (one argument)",
        ));
    }
    if !arity("init").is_empty() && !arity("init").contains(&0) {
        return Err(missing("`fn init()` takes no argument"));
    }
    Ok(ast)
}

/// The parameter names a script reads: every `params.NAME`, `params?.NAME` and
/// `params["NAME"]` outside comments and strings; none (unknown) when the script uses
/// `params` in any other way (passes it on, keeps it in a variable), so that a check against
/// this list never refuses a parameter the script may read.
pub fn params_read(source: &str) -> Option<std::collections::BTreeSet<String>> {
    let (code, strings) = strip_comments_and_strings(source);
    let bytes = code.as_bytes();
    let is_ident = |b: u8| b.is_ascii_alphanumeric() || b == b'_';
    let mut names = std::collections::BTreeSet::new();
    let mut at = 0;
    while let Some(found) = code[at..].find("params") {
        let (start, end) = (at + found, at + found + "params".len());
        at = end;
        if start > 0 && is_ident(bytes[start - 1]) || end < bytes.len() && is_ident(bytes[end]) {
            continue;
        }
        let rest = code[end..].trim_start();
        let rest = rest.strip_prefix('?').unwrap_or(rest);
        if let Some(field) = rest.strip_prefix('.') {
            let field = field.trim_start();
            let len = field.bytes().take_while(|&b| is_ident(b)).count();
            if len == 0 {
                return None;
            }
            names.insert(field[..len].to_owned());
        } else if let Some(index) = rest.strip_prefix('[') {
            // A string literal was replaced by `"K"`, K its number in `strings`.
            let quoted = index.trim_start().strip_prefix('"')?;
            let k: usize = quoted.split('"').next()?.parse().ok()?;
            names.insert(strings.get(k)?.clone());
        } else {
            return None;
        }
    }
    Some(names)
}

/// `source` with its comments blanked and each string literal replaced by `"K"`, K its
/// number in the list of their texts (so that a `params` inside one is not code).
fn strip_comments_and_strings(source: &str) -> (String, Vec<String>) {
    let mut out = String::with_capacity(source.len());
    let mut strings = Vec::new();
    let mut chars = source.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '/' if chars.peek() == Some(&'/') => {
                for c in chars.by_ref() {
                    if c == '\n' {
                        out.push('\n');
                        break;
                    }
                }
            }
            '/' if chars.peek() == Some(&'*') => {
                chars.next();
                let mut last = ' ';
                for c in chars.by_ref() {
                    if last == '*' && c == '/' {
                        break;
                    }
                    last = c;
                }
                out.push(' ');
            }
            '"' | '`' | '\'' => {
                let mut text = String::new();
                while let Some(inner) = chars.next() {
                    match inner {
                        '\\' => text.extend(chars.next()),
                        q if q == c => break,
                        other => text.push(other),
                    }
                }
                out.push_str(&format!("\"{}\"", strings.len()));
                strings.push(text);
            }
            other => out.push(other),
        }
    }
    (out, strings)
}

/// The error for a parameter the script never reads, with the names it does.
fn unknown_param(
    path: &str,
    name: &str,
    read: &std::collections::BTreeSet<String>,
) -> InvalidConfig {
    let mut e = InvalidConfig::unknown(
        format!("params.{name}"),
        "parameter",
        name,
        read.iter().map(String::as_str),
    );
    let names: Vec<&str> = read.iter().map(String::as_str).collect();
    e.message += &if names.is_empty() {
        format!(" (`{path}` reads no ctx.params)")
    } else {
        format!(" (`{path}` reads: {})", names.join(", "))
    };
    e
}

/// A script policy: the compiled script, its params and its state per scope.
pub struct Script {
    name: String,
    engine: Engine,
    ast: AST,
    params: ScriptParams,
    /// The FSM's and the commands' names as Rhai strings, made once.
    names: Vec<(String, ImmutableString)>,
    scope: Scope,
    initial: Dynamic,
    state: Dynamic,
    entries: Entries<Dynamic>,
    /// Most operations one call may take (for its error).
    max_operations: u64,
}

impl fmt::Debug for Script {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Script")
            .field("name", &self.name)
            .field("scope", &self.scope)
            .field("state", &self.state)
            .field("entries", &self.entries.len())
            .finish_non_exhaustive()
    }
}

impl Script {
    /// Builds it from its config: `script_source` (filled in by the config loader from
    /// `script`), `params` (any finite numbers), `max_operations`, `scope`. Errors carry paths
    /// relative to the `learning_rate` table.
    pub fn build(
        config: &LearningRateConfig,
    ) -> Result<Box<dyn LearningRatePolicy>, InvalidConfig> {
        let Some(path) = &config.script else {
            return Err(InvalidConfig::new(
                "script",
                "policy = \"script\" needs the script's file: script = \"policies/my_rule.rhai\"",
            ));
        };
        let Some(source) = &config.script_source else {
            return Err(InvalidConfig::new(
                "script",
                format!("`{path}` was not read (configs are loaded by lida_config::load_agent)"),
            ));
        };
        let max_operations = config.max_operations.unwrap_or(DEFAULT_MAX_OPERATIONS);
        if max_operations == 0 {
            return Err(InvalidConfig::new("max_operations", "must be at least 1"));
        }
        let ast =
            compile(source).map_err(|e| InvalidConfig::new("script", format!("{path}:{e}")))?;
        let read = params_read(source);
        let mut params = Map::new();
        for (name, &value) in &config.params {
            // A script that reads no parameter at all may still be given some (an agent that
            // extends another keeps its policy's params): only a script that reads some of
            // them has a misspelling to catch.
            if let Some(read) = read
                .as_ref()
                .filter(|read| !read.is_empty() && !read.contains(name))
            {
                return Err(unknown_param(path, name, read));
            }
            if !value.is_finite() {
                let message = format!("must be a finite number, got {value}");
                return Err(InvalidConfig::new(format!("params.{name}"), message));
            }
            params.insert(name.into(), Dynamic::from_float(value));
        }
        let mut script = Self {
            name: format!("script:{path}"),
            engine: engine(max_operations),
            ast,
            params: ScriptParams(std::sync::Arc::new(params)),
            names: Vec::new(),
            scope: config.scope.unwrap_or_default(),
            initial: Dynamic::from_map(Map::new()),
            state: Dynamic::UNIT,
            entries: Entries::default(),
            max_operations,
        };
        script.initial = script
            .init()
            .map_err(|e| InvalidConfig::new("script", format!("{path}: {e}")))?;
        script.state = script.initial.clone();
        Ok(Box::new(script))
    }

    /// `name` as a Rhai string, made at its first use.
    fn name_of(&mut self, name: &str) -> ImmutableString {
        if let Some((_, s)) = self.names.iter().find(|(n, _)| n == name) {
            return s.clone();
        }
        let s = ImmutableString::from(name);
        self.names.push((name.to_owned(), s.clone()));
        s
    }

    /// A runtime error of `fn <function>` in our words, at the script's file and line.
    fn explain(&self, function: &str, error: &rhai::EvalAltResult) -> String {
        let file = self.name.strip_prefix("script:").unwrap_or(&self.name);
        super::script_error::explain(file, function, error, self.max_operations)
    }

    /// The state `fn init()` gives (an empty map without one).
    fn init(&self) -> Result<Dynamic, PolicyFailure> {
        if !self.ast.iter_functions().any(|f| f.name == "init") {
            return Ok(Dynamic::from_map(Map::new()));
        }
        let options = CallFnOptions::new().eval_ast(false);
        let state: Dynamic = self
            .engine
            .call_fn_with_options(options, &mut RhaiScope::new(), &self.ast, "init", ())
            .map_err(|e| PolicyFailure::new(self.explain("init()", &e)))?;
        if !state.is_map() {
            let message = format!(
                "fn init() must return an object map, got {}",
                state.type_name()
            );
            return Err(PolicyFailure::new(message));
        }
        Ok(state)
    }
}

/// A number as f64 (Rhai integers too).
fn number(value: &Dynamic) -> Option<f64> {
    value
        .as_float()
        .ok()
        .or_else(|| value.as_int().ok().map(|i| i as f64))
}

/// β (and the memory) from what `fn beta` returned.
fn rate_of(value: &Dynamic, ctx: &UpdateContext<'_>) -> Result<Rate, PolicyFailure> {
    if let Some(beta) = number(value) {
        return Ok(Rate::with_fsm_memory(beta, ctx));
    }
    let bad = || {
        PolicyFailure::new(format!(
            "fn beta(ctx) must return a number or #{{beta, n, s}}, got {}",
            value.type_name()
        ))
    };
    let map = value.read_lock::<Map>().ok_or_else(bad)?;
    let field = |name: &str| map.get(name).map(|v| number(v).ok_or_else(bad)).transpose();
    let beta = field("beta")?.ok_or_else(bad)?;
    let fsm = Rate::with_fsm_memory(beta, ctx);
    Ok(Rate {
        beta,
        n: field("n")?.unwrap_or(fsm.n),
        s: field("s")?.unwrap_or(fsm.s),
    })
}

impl LearningRatePolicy for Script {
    fn name(&self) -> &str {
        &self.name
    }

    fn rate(&mut self, ctx: &UpdateContext<'_>) -> Result<Rate, PolicyFailure> {
        let (fsm, command) = (self.name_of(ctx.fsm), self.name_of(ctx.command));
        let argument = Dynamic::from(ScriptContext::new(ctx, fsm, command, &self.params));
        let initial = &self.initial;
        let this = match self.scope {
            Scope::Fsm => &mut self.state,
            Scope::Entry => self.entries.get_or(ctx.entry, || initial.clone()),
        };
        let options = CallFnOptions::new().eval_ast(false).bind_this_ptr(this);
        let value: Dynamic = self
            .engine
            .call_fn_with_options(
                options,
                &mut RhaiScope::new(),
                &self.ast,
                "beta",
                (argument,),
            )
            .map_err(|e| PolicyFailure::new(self.explain("beta(ctx)", &e)))?;
        rate_of(&value, ctx)
    }

    fn snapshot(&self) -> Result<serde_json::Value, serde_json::Error> {
        Ok(serde_json::json!({
            "state": serde_json::to_value(&self.state)?,
            "entries": serde_json::to_value(&self.entries)?,
        }))
    }

    fn restore(&mut self, state: serde_json::Value) -> Result<(), serde_json::Error> {
        #[derive(serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        struct Saved {
            state: Dynamic,
            entries: Entries<Dynamic>,
        }
        let saved: Saved = serde_json::from_value(state)?;
        self.state = saved.state;
        self.entries = saved.entries;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::super::testing::*;
    use super::*;

    fn script(
        source: &str,
        kv: &[(&str, f64)],
        scope: Option<Scope>,
    ) -> Box<dyn LearningRatePolicy> {
        let mut c = config("script", scope, kv);
        c.script = Some("test.rhai".into());
        c.script_source = Some(source.into());
        Script::build(&c).unwrap()
    }

    #[test]
    fn beta_sees_the_context_the_params_and_its_state() {
        let source = "fn init() { #{ calls: 0 } }
                      fn beta(ctx) { this.calls += 1; ctx.params.k * this.calls + ctx.visits * 0.0 }";
        let mut p = script(source, &[("k", 0.25)], None);
        assert_close(
            &betas(p.as_mut(), &[(0, 1.0), (1, 2.0), (0, 3.0)]),
            &[0.25, 0.5, 0.75],
        );
        assert_eq!(p.name(), "script:test.rhai");
        let mut e = script(source, &[("k", 0.25)], Some(Scope::Entry));
        assert_close(
            &betas(e.as_mut(), &[(0, 1.0), (1, 2.0), (0, 3.0)]),
            &[0.25, 0.25, 0.5],
        );
    }

    #[test]
    fn a_map_gives_the_memory_and_the_state_round_trips() {
        let source =
            "fn beta(ctx) { this.n = (this.n ?? 0.0) + 1.0; #{ beta: 0.5, n: this.n, s: 7 } }";
        let mut p = script(source, &[], None);
        let rate = p.rate(&ctx(0, 1.0, 0)).unwrap();
        assert_eq!((rate.beta, rate.n, rate.s), (0.5, 1.0, 7.0));
        let saved = p.snapshot().unwrap();
        let mut q = script(source, &[], None);
        q.restore(saved).unwrap();
        assert_eq!(q.rate(&ctx(0, 1.0, 0)).unwrap().n, 2.0);
    }

    #[test]
    fn runaway_and_failing_scripts_are_failures_not_panics() {
        let mut c = config("script", None, &[]);
        c.script = Some("loop.rhai".into());
        c.script_source = Some("fn beta(ctx) { loop { } }".into());
        c.max_operations = Some(1000);
        let mut p = Script::build(&c).unwrap();
        let e = p.rate(&ctx(0, 1.0, 0)).unwrap_err();
        assert!(
            e.0.contains("more than max_operations = 1000 operations"),
            "{e}"
        );
        let mut q = script("fn beta(ctx) {\n  ctx.no_such + 1\n}", &[], None);
        let e = q.rate(&ctx(0, 1.0, 0)).unwrap_err();
        // Rhai said `Function not found: get$no_such (ScriptContext)`.
        assert!(
            e.0.contains("test.rhai:2: in fn beta(ctx): `no_such`: ctx has no such field (it has: fsm, command, params, state"),
            "{e}"
        );
        let mut r = script("fn beta(ctx) { \"half\" }", &[], None);
        assert!(r.rate(&ctx(0, 1.0, 0)).unwrap_err().0.contains("string"));
    }

    #[test]
    fn numbers_compare_exactly() {
        let source = "fn beta(ctx) {
            let tiny = 5.551115123125783e-17;
            let all = [tiny != 0.0, tiny > 0.0, !(tiny == 0.0), 1.0 + 1e-16 >= 1.0,
                       !(0.1 + 0.2 == 0.3), 1 < 1.5, 2.0 == 2, 0.0 <= 0.0];
            if all.all(|x| x) { 1.0 } else { 0.0 }
        }";
        let mut p = script(source, &[], None);
        assert_eq!(p.rate(&ctx(0, 1.0, 0)).unwrap().beta, 1.0);
    }

    #[test]
    fn the_params_a_script_reads_are_found_and_others_refused() {
        let source = "// params.commented is not read\n\
                      fn beta(ctx) { let s = \"params.quoted\"; /* params.x */\n\
                      (ctx.params.lambda ?? 0.9) * (ctx.params?.floor ?? 0.1) + ctx.params[\"k\"] }";
        let read = params_read(source).unwrap();
        assert_eq!(
            read.into_iter().collect::<Vec<_>>(),
            ["floor", "k", "lambda"]
        );
        assert_eq!(
            params_read("fn beta(ctx) { let p = ctx.params; p.x }"),
            None
        );
        assert_eq!(params_read("fn beta(ctx) { 0.5 }").unwrap().len(), 0);
        let mut c = config("script", None, &[("lamda", 0.8)]);
        c.script = Some("agreement.rhai".into());
        c.script_source = Some("fn beta(ctx) { ctx.params.lambda ?? 0.9 }".into());
        let e = Script::build(&c).unwrap_err();
        assert_eq!(e.path, "params.lamda");
        assert_eq!(
            e.message,
            "unknown parameter `lamda` (`agreement.rhai` reads: lambda)"
        );
        assert_eq!(e.candidates, ["lambda"]);
        c.params = [("lambda".to_owned(), 0.8)].into();
        assert!(Script::build(&c).is_ok());
    }

    #[test]
    fn syntax_errors_say_where() {
        let e = compile("fn beta(ctx) {\n  let x = ;\n}").unwrap_err();
        assert_eq!((e.line, e.column.is_some()), (Some(2), true), "{e}");
        assert!(
            compile("fn other(ctx) { 1.0 }")
                .unwrap_err()
                .message
                .contains("fn beta")
        );
        assert!(compile("fn init(x) { #{} } fn beta(ctx) { 1.0 }").is_err());
        let mut c = config("script", None, &[]);
        assert_eq!(Script::build(&c).unwrap_err().path, "script");
        c.script = Some("x.rhai".into());
        c.script_source = Some("fn init() { 3 } fn beta(ctx) { 1.0 }".into());
        assert!(
            Script::build(&c)
                .unwrap_err()
                .message
                .contains("object map")
        );
    }
}
