//! The whole protocol on a tiny task file: plan, tuning runs, the choice per condition and
//! shared, held-out runs, the database (resumed: a second run adds nothing), and the same
//! numbers from a built-in, its Rhai script and a remote server (here a server in process).

use lida_lab::select::Mode;
use lida_lab::{LabDb, LabFile, Plan};
use lida_sms::PolicyRegistry;
use lida_sms::policy::{PolicyServer, RemoteQuery};
use std::path::Path;
use std::time::Duration;

const TASK: &str = r#"
name = "tiny"
budget = 3
tune_seeds = [0, 1]
eval_seeds = { from = 30, count = 2 }
share = ["z"]

[task]
kind = "herzfeld"
trials = 200
z = [0.9, 0.1]
noise_sd = [0.0]
bins = 4

[[policy]]
policy = "constant"
grid.beta = { log = [0.001, 1.0] }

[[policy]]
policy = "dynamic"
grid.theta = [0.1, 1.0, 10.0]

[[policy]]
label = "dynamic_script"
policy = "script"
script = "dynamic.rhai"
grid.theta = [0.1, 1.0, 10.0]

[[policy]]
label = "dynamic_remote"
policy = "remote"
grid.theta = [0.1, 1.0, 10.0]
"#;

/// A policy server answering the paper's rule from the query's FSM-wide n and s.
#[derive(Debug)]
struct PaperRule;

impl PolicyServer for PaperRule {
    fn ask(&self, _fsm: &str, query: Vec<u8>, _: Duration) -> Result<Vec<u8>, String> {
        let q: RemoteQuery = serde_json::from_slice(&query).map_err(|e| e.to_string())?;
        let t = q.n as f64 - 2.0 * q.s as f64;
        let beta = 1.0 / (1.0 + (-t * q.params["theta"]).exp());
        Ok(serde_json::json!({ "beta": beta }).to_string().into_bytes())
    }
}

fn plan(dir: &Path) -> (Plan, PolicyRegistry) {
    let root =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../agent_configs/policies/dynamic.rhai");
    std::fs::copy(root, dir.join("dynamic.rhai")).unwrap();
    let file = LabFile::parse(&dir.join("tiny.toml"), TASK.into()).unwrap();
    let mut plan = Plan::new(file).unwrap();
    let mut registry = PolicyRegistry::with_builtins();
    registry.connect_remote(std::sync::Arc::new(PaperRule));
    plan.validate(&registry).unwrap();
    (plan, registry)
}

#[test]
fn tuning_choice_and_held_out_runs_resume_and_agree_across_interfaces() {
    let dir = tempfile::tempdir().unwrap();
    let (plan, registry) = plan(dir.path());
    assert_eq!(plan.cells().len(), 4 * 3 * 2);
    let mut db = LabDb::open(&dir.path().join("results.sqlite")).unwrap();
    db.record(&plan, "now").unwrap();
    let summary = lida_lab::run::run(&plan, &registry, &mut db, &()).unwrap();
    assert_eq!(summary.ran[0], 24 * 2);
    assert_eq!(summary.failed.0, 0, "{:?}", summary.failed.1);
    // constant: β = 1 for z = 0.9, the smallest β for z = 0.1.
    let constant = &summary.choices[0];
    assert_eq!(
        (constant.mode, constant.settings.clone()),
        (Mode::PerCondition, vec![2, 0])
    );
    assert_eq!(summary.choices[1].mode, Mode::Shared);
    // The held-out phase ran every chosen cell on both fresh seeds, no other.
    let outcomes = db.outcomes().unwrap();
    let held_out: Vec<_> = outcomes.keys().filter(|(_, s)| *s >= 30).collect();
    assert_eq!(held_out.len(), summary.ran[1]);
    assert!(summary.ran[1] >= 2 * 2 && summary.ran[1] % 2 == 0);
    // Built-in, script and remote: the same rule, the same numbers, cell by cell.
    let per = plan.cells().len() as u32 / 4;
    for ((cell, seed), o) in outcomes
        .iter()
        .filter(|((c, _), _)| (per..2 * per).contains(c))
    {
        for other in [cell + per, cell + 2 * per] {
            if let Some(p) = outcomes.get(&(other, *seed)) {
                assert_eq!(o.scores, p.scores, "cell {cell} vs {other}, seed {seed}");
            }
        }
    }
    let again = lida_lab::run::run(&plan, &registry, &mut db, &()).unwrap();
    assert_eq!(again.ran, [0, 0], "a second run finds everything done");
    assert_eq!(again.choices, summary.choices);
}

#[test]
fn a_database_of_another_task_file_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let (plan, _) = plan(dir.path());
    let mut db = LabDb::open(&dir.path().join("results.sqlite")).unwrap();
    db.record(&plan, "now").unwrap();
    let other = LabFile::parse(
        &dir.path().join("t.toml"),
        TASK.replace("trials = 200", "trials = 300"),
    )
    .unwrap();
    let other = Plan::new(other).unwrap();
    let e = db.record(&other, "now").unwrap_err().to_string();
    assert!(e.contains("another task file"), "{e}");
}

#[test]
fn bad_grids_name_the_policy_and_the_line() {
    let dir = Path::new("t.toml");
    let wrong_budget = TASK.replace(
        "grid.theta = [0.1, 1.0, 10.0]\n\n[[policy]]\nlabel = \"dynamic_script\"",
        "grid.theta = [0.1, 1.0]\n\n[[policy]]\nlabel = \"dynamic_script\"",
    );
    let e = Plan::new(LabFile::parse(dir, wrong_budget).unwrap()).unwrap_err();
    assert_eq!(e.field.as_deref(), Some("grid"), "{e}");
    assert!(e.message.contains("2 settings, the budget is 3"), "{e}");
    assert_eq!(e.line, Some(19), "{e}");
    let bad_param = TASK.replace(
        "grid.theta = [0.1, 1.0, 10.0]\n\n[[policy]]\nlabel = \"dynamic_script\"",
        "grid.tetha = [0.1, 1.0, 10.0]\n\n[[policy]]\nlabel = \"dynamic_script\"",
    );
    let mut plan = Plan::new(LabFile::parse(dir, bad_param).unwrap()).unwrap();
    let e = plan.validate(&PolicyRegistry::with_builtins()).unwrap_err();
    assert_eq!(e.field.as_deref(), Some("params.tetha"), "{e}");
    assert_eq!(e.line, Some(19), "{e}");
    let share = TASK.replace("share = [\"z\"]", "share = [\"zz\"]");
    let e = Plan::new(LabFile::parse(dir, share).unwrap()).unwrap_err();
    assert!(e.message.contains("`zz` is no condition parameter"), "{e}");
}
