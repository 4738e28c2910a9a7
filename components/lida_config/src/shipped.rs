//! The shipped configs, scripts and sweep files, built into the library: what a name such as
//! `agent_configs/dynamic.toml` means when no such file is at hand, and where an `extends`
//! looks after the extending file's own folder. A shipped file read from here goes by the path
//! `<built-in>/<its name>` (gcc's and clang's name for what no file holds), so errors name it
//! and its own `extends` and `script` resolve among the shipped files.

use crate::error::ConfigError;
use std::path::{Path, PathBuf};

/// The folder a shipped file's path starts with when it is read from the library.
pub const BUILT_IN_DIR: &str = "<built-in>";

/// The folders a shipped base is looked for in, after the extending file's own.
const BASE_DIRS: [&str; 2] = ["agent_configs", "world_configs"];

/// Every shipped config (and script): its path in a checkout (the name it goes by), and its
/// text.
pub const FILES: &[(&str, &str)] = &[
    (
        "agent_configs/base.toml",
        include_str!("../../../agent_configs/base.toml"),
    ),
    (
        "agent_configs/consistency.toml",
        include_str!("../../../agent_configs/consistency.toml"),
    ),
    (
        "agent_configs/consistency_script.toml",
        include_str!("../../../agent_configs/consistency_script.toml"),
    ),
    (
        "agent_configs/constant_0.1.toml",
        include_str!("../../../agent_configs/constant_0.1.toml"),
    ),
    (
        "agent_configs/constant_0.5.toml",
        include_str!("../../../agent_configs/constant_0.5.toml"),
    ),
    (
        "agent_configs/constant_0.9.toml",
        include_str!("../../../agent_configs/constant_0.9.toml"),
    ),
    (
        "agent_configs/dynamic.toml",
        include_str!("../../../agent_configs/dynamic.toml"),
    ),
    (
        "agent_configs/dynamic_remote.toml",
        include_str!("../../../agent_configs/dynamic_remote.toml"),
    ),
    (
        "agent_configs/dynamic_script.toml",
        include_str!("../../../agent_configs/dynamic_script.toml"),
    ),
    (
        "agent_configs/handcoded.toml",
        include_str!("../../../agent_configs/handcoded.toml"),
    ),
    (
        "agent_configs/random.toml",
        include_str!("../../../agent_configs/random.toml"),
    ),
    (
        "agent_configs/reference.toml",
        include_str!("../../../agent_configs/reference.toml"),
    ),
    (
        "world_configs/heavy_boxes_at_4.toml",
        include_str!("../../../world_configs/heavy_boxes_at_4.toml"),
    ),
    (
        "world_configs/heavy_boxes_on_rough_ground.toml",
        include_str!("../../../world_configs/heavy_boxes_on_rough_ground.toml"),
    ),
    (
        "world_configs/layout_far.toml",
        include_str!("../../../world_configs/layout_far.toml"),
    ),
    (
        "world_configs/layout_near.toml",
        include_str!("../../../world_configs/layout_near.toml"),
    ),
    (
        "world_configs/layout_wide.toml",
        include_str!("../../../world_configs/layout_wide.toml"),
    ),
    (
        "world_configs/switching_heavy.toml",
        include_str!("../../../world_configs/switching_heavy.toml"),
    ),
    (
        "world_configs/noisy_sensors.toml",
        include_str!("../../../world_configs/noisy_sensors.toml"),
    ),
    (
        "world_configs/paper_arena.toml",
        include_str!("../../../world_configs/paper_arena.toml"),
    ),
    (
        "world_configs/paper_calibrated.toml",
        include_str!("../../../world_configs/paper_calibrated.toml"),
    ),
    (
        "world_configs/switching_mirror.toml",
        include_str!("../../../world_configs/switching_mirror.toml"),
    ),
    // The experiments as sweeps (`lida sweep experiments/paper.toml`, ...).
    (
        "experiments/ablations.toml",
        include_str!("../../../experiments/ablations.toml"),
    ),
    (
        "experiments/beta.toml",
        include_str!("../../../experiments/beta.toml"),
    ),
    (
        "experiments/graphs.toml",
        include_str!("../../../experiments/graphs.toml"),
    ),
    (
        "experiments/layouts.toml",
        include_str!("../../../experiments/layouts.toml"),
    ),
    (
        "experiments/noise.toml",
        include_str!("../../../experiments/noise.toml"),
    ),
    (
        "experiments/policies.toml",
        include_str!("../../../experiments/policies.toml"),
    ),
    (
        "experiments/switching.toml",
        include_str!("../../../experiments/switching.toml"),
    ),
    (
        "experiments/theta.toml",
        include_str!("../../../experiments/theta.toml"),
    ),
    (
        "experiments/paper.toml",
        include_str!("../../../experiments/paper.toml"),
    ),
    (
        "experiments/calibrate_world.toml",
        include_str!("../../../experiments/calibrate_world.toml"),
    ),
    (
        "experiments/calibrate_world_check.toml",
        include_str!("../../../experiments/calibrate_world_check.toml"),
    ),
    (
        "experiments/calibrate_world_refine.toml",
        include_str!("../../../experiments/calibrate_world_refine.toml"),
    ),
    (
        "experiments/calibrate_world_stage3.toml",
        include_str!("../../../experiments/calibrate_world_stage3.toml"),
    ),
    (
        "experiments/calibrate_world_stage4.toml",
        include_str!("../../../experiments/calibrate_world_stage4.toml"),
    ),
    (
        "experiments/calibrate_world_stage5.toml",
        include_str!("../../../experiments/calibrate_world_stage5.toml"),
    ),
    (
        "experiments/calibrate_world_stage6.toml",
        include_str!("../../../experiments/calibrate_world_stage6.toml"),
    ),
    (
        "experiments/consistency.toml",
        include_str!("../../../experiments/consistency.toml"),
    ),
    (
        "experiments/lab_bandit.toml",
        include_str!("../../../experiments/lab_bandit.toml"),
    ),
    (
        "experiments/bias_tune.toml",
        include_str!("../../../experiments/bias_tune.toml"),
    ),
    (
        "experiments/bias_tune_mirror.toml",
        include_str!("../../../experiments/bias_tune_mirror.toml"),
    ),
    (
        "experiments/lab_bandit_beta.toml",
        include_str!("../../../experiments/lab_bandit_beta.toml"),
    ),
    (
        "experiments/lab_bias.toml",
        include_str!("../../../experiments/lab_bias.toml"),
    ),
    (
        "experiments/lab_tracking_autostep.toml",
        include_str!("../../../experiments/lab_tracking_autostep.toml"),
    ),
    (
        "experiments/lab_herzfeld.toml",
        include_str!("../../../experiments/lab_herzfeld.toml"),
    ),
    (
        "experiments/lab_tracking.toml",
        include_str!("../../../experiments/lab_tracking.toml"),
    ),
    (
        "experiments/lab_tracking_short.toml",
        include_str!("../../../experiments/lab_tracking_short.toml"),
    ),
    (
        "experiments/paper_calibrated.toml",
        include_str!("../../../experiments/paper_calibrated.toml"),
    ),
    // The learning-rate scripts the shipped agents name (relative to them).
    (
        "agent_configs/policies/dynamic.rhai",
        include_str!("../../../agent_configs/policies/dynamic.rhai"),
    ),
    (
        "agent_configs/policies/consistency.rhai",
        include_str!("../../../agent_configs/policies/consistency.rhai"),
    ),
    (
        "agent_configs/policies/sample_average.rhai",
        include_str!("../../../agent_configs/policies/sample_average.rhai"),
    ),
    (
        "agent_configs/policies/surprise.rhai",
        include_str!("../../../agent_configs/policies/surprise.rhai"),
    ),
];

/// The text of the shipped file `path` names (`<built-in>/agent_configs/base.toml`), if it
/// names one.
pub fn built_in_text(path: &Path) -> Option<&'static str> {
    let name = path.strip_prefix(BUILT_IN_DIR).ok()?;
    FILES
        .iter()
        .find(|(shipped, _)| Path::new(shipped) == name)
        .map(|&(_, text)| text)
}

/// Reads `path`: a shipped file by its `<built-in>/...` path, else the file.
pub fn read_to_string(path: &Path) -> std::io::Result<String> {
    match built_in_text(path) {
        Some(text) => Ok(text.to_owned()),
        None => std::fs::read_to_string(path),
    }
}

/// The file `extends = "<base>"` in `file` (at `line`) means: `base` beside `file` if it is
/// there, else the shipped file of that name (`base` itself, or under `agent_configs/` or
/// `world_configs/`). Graph files name their bases the same way. The error names the
/// extending file and line and every path tried.
pub fn resolve_base(file: &Path, line: Option<usize>, base: &str) -> Result<PathBuf, ConfigError> {
    let dir = file.parent().unwrap_or(Path::new(""));
    let beside = dir.join(base);
    if built_in_text(&beside).is_some() || (!beside.starts_with(BUILT_IN_DIR) && beside.exists()) {
        return Ok(beside);
    }
    let shipped = std::iter::once(PathBuf::from(base))
        .chain(BASE_DIRS.iter().map(|d| Path::new(d).join(base)))
        .map(|name| Path::new(BUILT_IN_DIR).join(name));
    let mut tried = vec![beside.clone()];
    for candidate in shipped {
        if built_in_text(&candidate).is_some() {
            return Ok(candidate);
        }
        if !tried.contains(&candidate) {
            tried.push(candidate);
        }
    }
    let tried: Vec<String> = tried.iter().map(|p| p.display().to_string()).collect();
    Err(ConfigError {
        line,
        field: Some(crate::merge::EXTENDS.into()),
        message: format!(
            "no file `{base}` beside this file or among the shipped configs (tried {})",
            tried.join(", ")
        ),
        ..ConfigError::file(file, "")
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_base_is_looked_for_beside_the_file_then_among_the_shipped_ones() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("mine.toml");
        let shipped = resolve_base(&file, Some(1), "dynamic.toml").unwrap();
        assert_eq!(shipped, Path::new("<built-in>/agent_configs/dynamic.toml"));
        let world = resolve_base(&file, Some(1), "paper_arena.toml").unwrap();
        assert_eq!(
            world,
            Path::new("<built-in>/world_configs/paper_arena.toml")
        );
        // A shipped file's own base is its neighbour among the shipped files.
        let base = resolve_base(&shipped, Some(1), "base.toml").unwrap();
        assert_eq!(base, Path::new("<built-in>/agent_configs/base.toml"));
        assert!(built_in_text(&base).is_some());
        std::fs::write(dir.path().join("dynamic.toml"), "").unwrap();
        assert_eq!(
            resolve_base(&file, None, "dynamic.toml").unwrap(),
            dir.path().join("dynamic.toml")
        );
        let e = resolve_base(&file, Some(3), "nosuch.toml").unwrap_err();
        let text = e.to_string();
        assert!(text.starts_with(&format!("{}:3", file.display())), "{text}");
        for tried in [
            dir.path().join("nosuch.toml").display().to_string(),
            "<built-in>/nosuch.toml".into(),
            "<built-in>/agent_configs/nosuch.toml".into(),
            "<built-in>/world_configs/nosuch.toml".into(),
        ] {
            assert!(text.contains(&tried), "{tried} in {text}");
        }
    }
}
