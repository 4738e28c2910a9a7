//! `lida policies`: the learning-rate policies (built in, then `script` and `remote`), their rules, parameters (defaults and
//! accepted values), whether they take a `scope`, and where each comes from. Printed from the
//! same descriptions that validate agent files, so the list cannot drift from the code.

use anyhow::Result;
use clap::Args;
use lida_sms::policy::{BUILTINS, OPEN, PolicyInfo};
use serde_json::{Value, json};

/// Arguments of `lida policies`.
#[derive(Args, Debug)]
pub struct PoliciesArgs {
    /// Print JSON (one object per policy) instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Prints the built-ins, then the open ones (`script`, `remote`).
pub fn run(args: PoliciesArgs) -> Result<()> {
    let infos = BUILTINS.iter().chain(OPEN).map(|(info, _)| *info);
    if args.json {
        let all: Vec<Value> = infos.map(to_json).collect();
        println!("{}", serde_json::to_string_pretty(&all)?);
    } else {
        for info in infos {
            print!("{}", to_text(info));
        }
    }
    Ok(())
}

fn to_text(info: &PolicyInfo) -> String {
    let mut text = format!(
        "{}\n  rule:   {}\n  source: {}\n",
        info.name, info.rule, info.source
    );
    if info.scoped {
        text += "  scope = \"fsm\" (default: one memory per FSM) | \"entry\" (one per Q entry)\n";
    }
    for p in info.params {
        let default = p
            .default
            .map_or("required".to_owned(), |d| format!("default {d}"));
        text += &format!("  params.{} ({default}; {}): {}\n", p.name, p.range, p.doc);
    }
    text + "\n"
}

fn to_json(info: &PolicyInfo) -> Value {
    let params: Vec<Value> = info
        .params
        .iter()
        .map(|p| {
            json!({
                "name": p.name,
                "default": p.default,
                "range": p.range.to_string(),
                "doc": p.doc,
            })
        })
        .collect();
    json!({
        "name": info.name,
        "rule": info.rule,
        "source": info.source,
        "scopes": if info.scoped { json!(["fsm", "entry"]) } else { json!([]) },
        "params": params,
    })
}
