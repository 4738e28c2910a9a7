//! Nothing to guess (issue 28, item 6): each test is named after a mistake a newcomer made at
//! revision 69def94 that lida met with serde's words, with silence, or with the wrong file
//! (shared/reviews/first-hour-2026-12-25.md, task 7).
//! - An external's port without `schema`: "data did not match any variant of untagged enum
//!   InputDecl": `an_external_port_without_schema_is_a_plain_error_naming_the_field`.
//! - An output nobody reads ran without a word:
//!   `an_output_nobody_reads_is_warned_about_naming_the_component_and_its_line`.
//! - A misspelt Rhai parameter (`lamda`) took the script's default:
//!   `a_misspelt_script_parameter_is_an_error_with_did_you_mean`.
//! - `far_m` above the base's `range_m` was blamed on the base
//!   (`<built-in>/world_configs/paper_arena.toml:142`):
//!   `a_world_error_names_the_users_file_and_line_not_the_extends_base`.
//!
//! Against the baseline: `LIDA_TEST_BIN=<lida built at 69def94> cargo nextest run -p lida
//! --test silent_mistakes` (each test fails there).

mod common;

use common::lida;
use std::path::Path;
use std::process::Output;

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// A graph over the shipped cycle with a Python attention codelet, written into `dir` with the
/// built-in types' schemas (`lida graph --schemas`); `situation` is its input's table and
/// `coalition_list` the Global Workspace's inputs.
fn external_graph(dir: &Path, situation: &str, coalition_list: &str) -> std::path::PathBuf {
    let out = lida()
        .args(["graph", "--schemas"])
        .arg(dir.join("schemas"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "lida graph --schemas: {}",
        stderr(&out)
    );
    let text = format!(
        "extends = \"lida_cycle\"\n\
         [[component]]\n\
         name = \"bump_attention\"\n\
         kind = \"external\"\n\
         command = [\"python3\", \"bump_attention.py\"]\n\
         inputs.situation = {situation}\n\
         outputs.coalition = {{ type = \"Coalition\", schema = \"schemas/coalition.json\" }}\n\
         [[component]]\n\
         name = \"global_workspace\"\n\
         inputs = {{ coalition = {coalition_list} }}\n"
    );
    let file = dir.join("bump_graph.toml");
    std::fs::write(&file, text).unwrap();
    file
}

#[test]
fn an_external_port_without_schema_is_a_plain_error_naming_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let graph = external_graph(
        dir.path(),
        r#"{ from = "csm/situation", type = "Situation" }"#,
        r#"["attention/coalition", "bump_attention/coalition"]"#,
    );
    let out = lida()
        .arg("graph")
        .arg("--graph")
        .arg(&graph)
        .output()
        .unwrap();
    let said = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{said}");
    assert!(!said.contains("untagged enum"), "serde's words: {said}");
    assert!(
        said.contains("bump_graph.toml:6:")
            && said.contains("field `component[0].inputs.situation.schema`")
            && said.contains("`schema` missing"),
        "{said}"
    );
}

#[test]
fn an_output_nobody_reads_is_warned_about_naming_the_component_and_its_line() {
    let dir = tempfile::tempdir().unwrap();
    // The Global Workspace's list forgets the new codelet.
    let situation =
        r#"{ from = "csm/situation", type = "Situation", schema = "schemas/situation.json" }"#;
    let graph = external_graph(dir.path(), situation, r#"["attention/coalition"]"#);
    let out = lida()
        .env("RUST_LOG", "warn")
        .arg("graph")
        .arg("--graph")
        .arg(&graph)
        .output()
        .unwrap();
    let said = stderr(&out);
    assert!(out.status.success(), "{said}");
    assert!(
        said.contains("bump_graph.toml:7:")
            && said.contains("nobody reads the output of `bump_attention` (coalition)"),
        "{said}"
    );
    // Wired, it is quiet.
    let graph = external_graph(
        dir.path(),
        situation,
        r#"["attention/coalition", "bump_attention/coalition"]"#,
    );
    let out = lida()
        .env("RUST_LOG", "warn")
        .arg("graph")
        .arg("--graph")
        .arg(&graph)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(!stderr(&out).contains("nobody reads"), "{}", stderr(&out));
}

#[test]
fn a_misspelt_script_parameter_is_an_error_with_did_you_mean() {
    let dir = tempfile::tempdir().unwrap();
    let script = "// β: a forgetting average of sign agreement\n\
                  fn beta(ctx) {\n\
                  \x20   let lambda = ctx.params.lambda ?? 0.8;\n\
                  \x20   let floor = ctx.params.floor ?? 0.05;\n\
                  \x20   floor + (1.0 - floor) * lambda\n\
                  }\n";
    std::fs::write(dir.path().join("agreement.rhai"), script).unwrap();
    let agent = |params: &str| {
        let text = format!(
            "extends = \"base.toml\"\n[sms]\nlearning_rate = {{ policy = \"script\", script = \
             \"agreement.rhai\", params = {{ {params} }} }}\n"
        );
        let file = dir.path().join("agreement.toml");
        std::fs::write(&file, text).unwrap();
        lida()
            .arg("run")
            .arg("--agent")
            .arg(&file)
            .args(["--trials", "1", "--steps", "5"])
            .output()
            .unwrap()
    };
    let out = agent("lamda = 0.8, floor = 0.05");
    let said = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{said}");
    assert!(
        said.contains("agreement.toml:3:")
            && said.contains("unknown parameter `lamda`")
            && said.contains("reads: floor, lambda")
            && said.contains("did you mean `lambda`?"),
        "{said}"
    );
    let out = agent("lambda = 0.8, floor = 0.05");
    assert!(out.status.success(), "{}", stderr(&out));
}

#[test]
fn a_world_error_names_the_users_file_and_line_not_the_extends_base() {
    let dir = tempfile::tempdir().unwrap();
    let world = dir.path().join("bad_world.toml");
    let text = "extends = \"paper_arena.toml\"\n\n[robot.sensing]\nfar_m = 0.5\n";
    std::fs::write(&world, text).unwrap();
    let out = lida()
        .arg("run")
        .arg("--world")
        .arg(&world)
        .args(["--trials", "1", "--steps", "5"])
        .output()
        .unwrap();
    let said = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{said}");
    let first = said.lines().find(|l| l.starts_with("error:")).unwrap_or("");
    assert!(
        first.contains(&format!("{}:4:", world.display()))
            && first.contains("field `robot.sensing.far_m`")
            && first.contains("range_m must be at least far_m (0.5)"),
        "{said}"
    );
}
