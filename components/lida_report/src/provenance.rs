//! What a sweep ran, read back from its `results.sqlite`: the sweep file (its name and its
//! leading comment, where the prediction is written before the run), the agents and worlds of
//! its cells, the worlds' events and the regimes seen, trials × steps, the seeds, and the lida
//! version and git revision that ran it. `report.md` starts with it.

use rusqlite::Connection;
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};

/// What was run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Provenance {
    /// The sweep's name (its `name`, else its file's stem).
    pub name: String,
    /// The sweep file's path as given.
    pub path: String,
    /// The sweep file's leading comment lines, without their `#`.
    pub comment: Vec<String>,
    /// The agents, in cell order.
    pub agents: Vec<String>,
    /// Per world: the events that took effect (by trial, in words) and the regimes seen.
    pub worlds: BTreeMap<String, WorldChanges>,
    /// The runs' (trials, steps) plans.
    pub plans: BTreeSet<(i64, i64)>,
    /// The seeds run.
    pub seeds: BTreeSet<i64>,
    /// The lida version and git revision that ran the sweep, as it recorded them.
    pub lida_version: String,
    /// Its git revision (empty if unknown).
    pub git_revision: String,
}

/// A world's changes over the runs of its cells.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WorldChanges {
    /// Per trial (from 0): the events that took effect there.
    pub events: BTreeMap<u64, BTreeSet<String>>,
    /// The regimes that held at some point (`base` included).
    pub regimes: BTreeSet<String>,
    /// The trials (from 0) in which the regime in force changed in some run: within the trial,
    /// or at its start from the one the run's trial before ended in.
    pub switches: BTreeSet<u64>,
}

/// The sweep's recorded keys (`file`, `path`, `lida_version`, `git_revision`, ...).
fn sweep_keys(db: &Connection) -> rusqlite::Result<BTreeMap<String, String>> {
    let mut query = db.prepare("SELECT key, value FROM sweep")?;
    let rows = query.query_map([], |r| Ok((r.get(0)?, r.get(1)?)))?;
    rows.collect()
}

/// The leading comment of a sweep file, and its `name = "..."` if it has one.
fn comment_and_name(text: &str) -> (Vec<String>, Option<String>) {
    let comment = text
        .lines()
        .take_while(|l| l.trim_start().starts_with('#') || l.trim().is_empty())
        .filter_map(|l| l.trim_start().strip_prefix('#'))
        .map(|l| l.strip_prefix(' ').unwrap_or(l).to_owned())
        .collect();
    let name = text.lines().find_map(|l| {
        let rest = l
            .trim()
            .strip_prefix("name")?
            .trim_start()
            .strip_prefix('=')?;
        Some(rest.trim().trim_matches('"').to_owned())
    });
    (comment, name)
}

/// What the database says was run.
pub fn read(db: &Connection) -> rusqlite::Result<Provenance> {
    let keys = sweep_keys(db)?;
    let get = |k: &str| keys.get(k).cloned().unwrap_or_default();
    let (comment, name) = comment_and_name(&get("file"));
    let path = get("path");
    let stem = std::path::Path::new(&path)
        .file_stem()
        .map(|s| s.to_string_lossy().to_string());
    let mut p = Provenance {
        name: name.or(stem).unwrap_or_default(),
        path,
        comment,
        lida_version: get("lida_version"),
        git_revision: get("git_revision"),
        ..Provenance::default()
    };
    let mut cells = db.prepare("SELECT cell, agent, world FROM cells ORDER BY cell")?;
    let rows = cells.query_map([], |r| Ok((r.get::<_, i64>(0)?, r.get(1)?, r.get(2)?)))?;
    let mut world_of = BTreeMap::new();
    for row in rows {
        let (cell, agent, world): (i64, String, String) = row?;
        if !p.agents.contains(&agent) {
            p.agents.push(agent);
        }
        p.worlds.entry(world.clone()).or_default();
        world_of.insert(cell, world);
    }
    let mut runs = db.prepare("SELECT cell, seed, trials, steps, metrics FROM runs")?;
    let mut rows = runs.query([])?;
    while let Some(row) = rows.next()? {
        let cell: i64 = row.get(0)?;
        p.seeds.insert(row.get(1)?);
        let plan: (Option<i64>, Option<i64>) = (row.get(2)?, row.get(3)?);
        if let (Some(trials), Some(steps)) = plan {
            p.plans.insert((trials, steps));
        }
        let report: Option<String> = row.get(4)?;
        let report = report.and_then(|r| serde_json::from_str::<Value>(&r).ok());
        if let (Some(report), Some(world)) = (report, world_of.get(&cell)) {
            add_changes(p.worlds.entry(world.clone()).or_default(), &report);
        }
    }
    Ok(p)
}

/// The events, regimes and regime switches of one run's report.
fn add_changes(world: &mut WorldChanges, report: &Value) {
    let trials = report["trials"].as_array().into_iter().flatten();
    // The regime in force at the end of the run's trial before.
    let mut last: Option<String> = None;
    for trial in trials {
        let index = trial["trial"].as_u64().unwrap_or_default();
        let metrics = &trial["metrics"];
        for event in metrics["events"].as_array().into_iter().flatten() {
            if let Some(words) = event.as_str() {
                let at = world.events.entry(index).or_default();
                at.insert(words.to_owned());
            }
        }
        for span in metrics["regimes"].as_array().into_iter().flatten() {
            if let Some(regime) = span["regime"].as_str() {
                world.regimes.insert(regime.to_owned());
                if last.as_deref().is_some_and(|l| l != regime) {
                    world.switches.insert(index);
                }
                last = Some(regime.to_owned());
            }
        }
    }
}

/// The trials (from 0) at which any world's events took effect: marked on per-trial figures.
pub fn event_trials(p: &Provenance) -> Vec<u64> {
    let trials: BTreeSet<u64> = p
        .worlds
        .values()
        .flat_map(|w| w.events.keys().copied())
        .collect();
    trials.into_iter().collect()
}

/// The marks of per-trial figures: the trials where any world's events took effect, and
/// those where any world's regime switched.
pub fn marks(p: &Provenance) -> Vec<crate::chart::Mark> {
    use crate::chart::{Mark, MarkKind};
    let events = event_trials(p).into_iter().map(|trial| Mark {
        trial,
        what: MarkKind::Event,
    });
    let switches: BTreeSet<u64> = p
        .worlds
        .values()
        .flat_map(|w| w.switches.iter().copied())
        .collect();
    let switches = switches.into_iter().map(|trial| Mark {
        trial,
        what: MarkKind::RegimeSwitch,
    });
    events.chain(switches).collect()
}

/// The "What was run" section of `report.md`.
pub fn render(p: &Provenance) -> String {
    use std::fmt::Write;
    let mut md = String::from("## What was run\n\n");
    let _ = writeln!(md, "- sweep: **{}** (`{}`)", p.name, p.path);
    let revision = match p.git_revision.as_str() {
        "" => "unknown revision".to_owned(),
        r => format!("git revision {r}"),
    };
    let version = match p.lida_version.as_str() {
        "" => "an unrecorded version".to_owned(),
        v => v.to_owned(),
    };
    let _ = writeln!(md, "- run by lida {version}, {revision}");
    let plans: Vec<String> = p
        .plans
        .iter()
        .map(|(t, s)| format!("{t} trials × {s} steps"))
        .collect();
    let _ = writeln!(
        md,
        "- {} (trials count from 0 below, as everywhere)",
        plans.join(", ")
    );
    let _ = writeln!(md, "- seeds: {}", seeds(&p.seeds));
    let _ = writeln!(md, "- agents: {}", p.agents.join(", "));
    for (world, changes) in &p.worlds {
        let _ = writeln!(md, "- world {world}");
        for (trial, events) in &changes.events {
            for event in events {
                let _ = writeln!(md, "  - event in trial {trial}: {event}");
            }
        }
        if !changes.regimes.is_empty() {
            let seen: Vec<&str> = changes.regimes.iter().map(String::as_str).collect();
            let _ = writeln!(md, "  - regimes seen: {}", seen.join(", "));
        }
    }
    if !p.comment.is_empty() {
        md.push_str("\nThe sweep file's own words (written before the run):\n\n");
        for line in &p.comment {
            let _ = writeln!(md, "> {line}");
        }
    }
    md.push('\n');
    md
}

/// `0–29` for a run of seeds, else the list.
fn seeds(seeds: &BTreeSet<i64>) -> String {
    let (Some(first), Some(last)) = (seeds.first(), seeds.last()) else {
        return "none".into();
    };
    if (last - first + 1) as usize == seeds.len() {
        return format!("{first}–{last} ({} seeds)", seeds.len());
    }
    let all: Vec<String> = seeds.iter().map(i64::to_string).collect();
    all.join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::chart::{Mark, MarkKind};

    #[test]
    fn the_sweep_files_comment_and_name_are_read_and_rendered() {
        let text = "# The paper.\n#\n# Prediction: dynamic wins.\nname = \"paper\"\nagents = []\n";
        let (comment, name) = comment_and_name(text);
        assert_eq!(comment, ["The paper.", "", "Prediction: dynamic wins."]);
        assert_eq!(name.as_deref(), Some("paper"));
        let mut p = Provenance {
            name: "paper".into(),
            path: "experiments/paper.toml".into(),
            comment,
            agents: vec!["agent_configs/dynamic.toml".into()],
            plans: [(10, 500)].into(),
            seeds: (0..30).collect(),
            lida_version: "0.1.0".into(),
            git_revision: "abc".into(),
            ..Provenance::default()
        };
        let report = serde_json::json!({"trials": [
            {"trial": 0, "metrics": {"regimes": [{"from_step": 0, "regime": "base"}]}},
            {"trial": 1, "metrics": {"events": ["trial 1 step 0: box.*.mass = 4"]}},
        ]});
        add_changes(p.worlds.entry("w.toml".into()).or_default(), &report);
        let md = render(&p);
        for line in [
            "- sweep: **paper** (`experiments/paper.toml`)",
            "- run by lida 0.1.0, git revision abc",
            "- 10 trials × 500 steps",
            "- seeds: 0–29 (30 seeds)",
            "  - event in trial 1: trial 1 step 0: box.*.mass = 4",
            "  - regimes seen: base",
            "> Prediction: dynamic wins.",
        ] {
            assert!(md.contains(line), "{line} in {md}");
        }
        assert_eq!(event_trials(&p), [1]);
        assert!(marks(&p).iter().all(|m| m.what == MarkKind::Event));
    }

    #[test]
    fn a_regime_switch_is_marked_in_its_trial_within_it_or_at_its_start() {
        let mut p = Provenance::default();
        let span =
            |from: u32, regime: &str| serde_json::json!({"from_step": from, "regime": regime});
        let report = serde_json::json!({"trials": [
            {"trial": 0, "metrics": {"regimes": [span(0, "base")]}},
            {"trial": 1, "metrics": {"regimes": [span(0, "base"), span(50, "heavy")]}},
            {"trial": 2, "metrics": {"regimes": [span(0, "heavy")]}},
            {"trial": 3, "metrics": {"regimes": [span(0, "base")]}},
            {"trial": 4, "metrics": {"regimes": [span(0, "base")], "events": ["e"]}},
        ]});
        add_changes(p.worlds.entry("w.toml".into()).or_default(), &report);
        let mark = |trial, what| Mark { trial, what };
        assert_eq!(
            marks(&p),
            [
                mark(4, MarkKind::Event),
                mark(1, MarkKind::RegimeSwitch),
                mark(3, MarkKind::RegimeSwitch),
            ]
        );
    }
}
