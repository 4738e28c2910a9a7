//! A Rhai runtime error in lida's words: the script's file and line, the function, and for a
//! field of `ctx` that does not exist its name and the fields there are, instead of Rhai's
//! `Function not found: get$no_such (ScriptContext)`.

use rhai::EvalAltResult;

/// The fields a script's `ctx` has.
fn fields() -> Vec<&'static str> {
    let names = ["fsm", "command", "params"].into_iter();
    names
        .chain(super::script_context::INTS)
        .chain(super::script_context::FLOATS)
        .collect()
}

/// `error`, raised in `fn <function>` of the script `file` (run with `max_operations`), in
/// our words.
pub(super) fn explain(
    file: &str,
    function: &str,
    error: &EvalAltResult,
    max_operations: u64,
) -> String {
    // An error inside a function the script calls arrives wrapped in the call.
    let mut cause = error;
    while let EvalAltResult::ErrorInFunctionCall(_, _, inner, _) = cause {
        cause = inner;
    }
    let line = cause.position().line().or(error.position().line());
    let at = line.map_or_else(|| file.to_owned(), |l| format!("{file}:{l}"));
    let what = match cause {
        EvalAltResult::ErrorFunctionNotFound(signature, _) if signature.starts_with("get$") => {
            let field = signature["get$".len()..]
                .split([' ', '('])
                .next()
                .unwrap_or_default();
            format!(
                "`{field}`: ctx has no such field (it has: {})",
                fields().join(", ")
            )
        }
        EvalAltResult::ErrorPropertyNotFound(name, _) => format!("no field `{name}`"),
        EvalAltResult::ErrorDotExpr(text, _) if text.starts_with("Unknown property '") => {
            let field = text["Unknown property '".len()..]
                .split('\'')
                .next()
                .unwrap_or_default();
            format!(
                "`{field}`: ctx has no such field (it has: {})",
                fields().join(", ")
            )
        }
        EvalAltResult::ErrorVariableNotFound(name, _) => {
            format!("no variable `{name}` (fn {function} sees `ctx`, and its state as `this`)")
        }
        EvalAltResult::ErrorTooManyOperations(_) => format!(
            "more than max_operations = {max_operations} operations in one call (a loop that \
             does not end?)"
        ),
        other => {
            // Rhai's own words, without its position (the line is given above).
            let text = other.to_string();
            match text.rfind(" (line ") {
                Some(i) => text[..i].to_owned(),
                None => text,
            }
        }
    };
    format!("{at}: in fn {function}: {what}")
}
