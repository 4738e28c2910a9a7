//! An installed `lida` works from any folder: a copy of the binary runs `lida experiment` and
//! `lida launch` in an empty directory on the configs built into it, no `--help` shows a path
//! into the checkout it was built from, and logs written to a pipe carry no colour escapes.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A copy of the built `lida` in a directory of its own, as `cargo install` leaves it.
struct Installed {
    _dir: tempfile::TempDir,
    exe: PathBuf,
}

impl Installed {
    fn new() -> Self {
        let dir = tempfile::tempdir().unwrap();
        let exe = dir.path().join("bin/lida");
        std::fs::create_dir_all(exe.parent().unwrap()).unwrap();
        std::fs::copy(env!("CARGO_BIN_EXE_lida"), &exe).unwrap();
        Self { _dir: dir, exe }
    }

    /// `lida args` with the working directory `cwd` and the given `RUST_LOG`.
    fn run(&self, cwd: &Path, rust_log: &str, args: &[&str]) -> Output {
        Command::new(&self.exe)
            .current_dir(cwd)
            .env("RUST_LOG", rust_log)
            .env_remove("NO_COLOR")
            .args(args)
            .output()
            .expect("lida runs")
    }
}

fn text(out: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

#[test]
fn installed_experiment_runs_in_an_empty_folder() {
    let lida = Installed::new();
    let here = tempfile::tempdir().unwrap();
    let out_dir = here.path().join("out");
    let out = lida.run(
        here.path(),
        "lida::defaults=info",
        &[
            "experiment",
            "--seeds",
            "1",
            "--trials",
            "2",
            "--steps",
            "50",
            "--out",
            out_dir.to_str().unwrap(),
        ],
    );
    let printed = text(&out);
    assert!(out.status.success(), "{printed}");
    for file in [
        "runs.csv",
        "table1.csv",
        "table1.md",
        "summary.json",
        "figure5.png",
        "figure5.svg",
    ] {
        assert!(out_dir.join(file).is_file(), "{file} written:\n{printed}");
    }
    // Each condition and the world came from the copies built in, not from the checkout.
    for (condition, _) in lida_experiment::PAPER_TABLE1 {
        assert!(
            printed.contains(&format!(
                "agent_configs/{condition}.toml: not in the working directory"
            )),
            "{condition}:\n{printed}"
        );
    }
    assert!(
        printed.contains("world_configs/paper_arena.toml: not in the working directory"),
        "{printed}"
    );
    // Nothing but the outputs asked for is left in the working directory.
    let left: Vec<_> = std::fs::read_dir(here.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left, ["out"]);
}

#[test]
fn installed_launch_runs_in_an_empty_folder() {
    let lida = Installed::new();
    let here = tempfile::tempdir().unwrap();
    let run = common::run_id("installed");
    let out = lida.run(
        here.path(),
        "error",
        &[
            "launch",
            "--trials",
            "1",
            "--steps",
            "10",
            "--json",
            "--run-id",
            &run,
            "--listen",
            "tcp/127.0.0.1:0",
        ],
    );
    // The nodes read the built-in configs from the launcher's directory of them.
    let report: serde_json::Value = serde_json::from_str(&common::ok(out, "launch")).unwrap();
    assert_eq!(report["steps_run"], 10, "{report}");
    common::assert_no_orphans(&run);
}

/// The subcommands listed under "Commands:" in a help text (without `help`).
fn subcommands(help: &str) -> Vec<String> {
    help.lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .filter_map(|l| l.split_whitespace().next())
        .filter(|&name| name != "help")
        .map(str::to_owned)
        .collect()
}

#[test]
fn no_help_text_shows_a_build_path() {
    let lida = Installed::new();
    let here = tempfile::tempdir().unwrap();
    let crate_dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let checkout = crate_dir.join("../..").canonicalize().unwrap();
    let build_paths = [crate_dir.to_str().unwrap(), checkout.to_str().unwrap()];
    // Every command line, breadth first: `lida`, `lida run`, ..., `lida topic echo`.
    let mut queue: Vec<Vec<String>> = vec![Vec::new()];
    let mut seen = Vec::new();
    while let Some(command) = queue.pop() {
        let mut args: Vec<&str> = command.iter().map(String::as_str).collect();
        args.push("--help");
        let out = lida.run(here.path(), "warn", &args);
        let help = text(&out);
        assert!(out.status.success(), "lida {args:?}: {help}");
        for path in build_paths {
            assert!(!help.contains(path), "lida {args:?} shows {path}:\n{help}");
        }
        for sub in subcommands(&help) {
            let mut next = command.clone();
            next.push(sub);
            queue.push(next);
        }
        seen.push(command.join(" "));
    }
    for command in ["run", "experiment", "launch", "bench", "topic echo"] {
        assert!(seen.iter().any(|c| c == command), "{command} in {seen:?}");
    }
    let run = text(&lida.run(here.path(), "warn", &["run", "--help"]));
    assert!(
        run.contains("[default: agent_configs/dynamic.toml]")
            && run.contains("[default: world_configs/paper_arena.toml]"),
        "{run}"
    );
}

#[test]
fn logs_to_a_pipe_have_no_colour_escapes() {
    let lida = Installed::new();
    let here = tempfile::tempdir().unwrap();
    // At level info, `lida run` says that it uses the built-in configs.
    let out = lida.run(
        here.path(),
        "info",
        &["run", "--trials", "1", "--steps", "5"],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("INFO") && stderr.contains("built-in copy"),
        "a log line was written:\n{stderr}"
    );
    assert!(!stderr.contains("\x1b["), "no ANSI escape in:\n{stderr:?}");
}
