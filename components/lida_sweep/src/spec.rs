//! The sweep file as written: agents, worlds, seeds, the protocol, `[[axis]]` and `[[cell]]`
//! entries, each with the byte span it came from so that errors name its line.

use lida_config::LocatedFile;
use serde::Deserialize;
use std::collections::BTreeMap;

use toml::Spanned;

/// A sweep file, parsed.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// The sweep's name (the default output directory is `out/sweep/<name>`).
    pub name: String,
    /// Agent files, relative to the sweep file (shipped names also resolve to the built-ins).
    #[serde(default)]
    pub agents: Vec<Spanned<String>>,
    /// World files, as agents.
    pub worlds: Vec<Spanned<String>>,
    /// The component graph every cell runs (a path relative to the sweep file, or a shipped
    /// graph's name: `lida_cycle`, `two_codelets`); default the paper's. A `[[cell]]`'s
    /// `graph`, or an axis `path = "graph"`, overrides it.
    #[serde(default)]
    pub graph: Option<Spanned<String>>,
    /// The seeds every cell runs.
    pub seeds: Spanned<Seeds>,
    /// Trials per run.
    pub trials: u32,
    /// Steps per trial.
    pub steps: u32,
    /// The pusher's average reward is sampled every this many steps (default 50, as
    /// `lida experiment`).
    #[serde(default = "default_sample_every")]
    pub sample_every: u32,
    /// The axes: their product, for every agent and world, is the grid.
    #[serde(default, rename = "axis")]
    pub axes: Vec<Spanned<Axis>>,
    /// Extra named cells (controls, say), each an agent with overrides.
    #[serde(default, rename = "cell")]
    pub cells: Vec<Spanned<ExtraCell>>,
}

impl SweepSpec {
    /// The protocol every run of the sweep follows.
    pub fn plan(&self) -> crate::RunPlan {
        crate::RunPlan {
            trials: self.trials,
            steps: self.steps,
            sample_every: self.sample_every,
        }
    }
}

fn default_sample_every() -> u32 {
    50
}

/// The seeds: a list, or `count` consecutive seeds from `from`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(untagged, deny_unknown_fields)]
pub enum Seeds {
    /// `seeds = [0, 1, 2]`.
    List(Vec<u64>),
    /// `seeds = { from = 0, count = 30 }`.
    Range {
        /// The first seed.
        from: u64,
        /// How many.
        count: u64,
    },
}

impl Seeds {
    /// The seeds, in order.
    pub fn list(&self) -> Vec<u64> {
        match self {
            Seeds::List(seeds) => seeds.clone(),
            Seeds::Range { from, count } => (0..*count).map(|k| from + k).collect(),
        }
    }
}

/// One axis: a path into the agent (`agent:...`) or the world (`world:...`), or `graph` (its
/// values graphs, as the sweep's `graph`), and its values.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Axis {
    /// `agent:<dotted path>` or `world:<dotted path>` (see `lida_config::Override`), or
    /// [`GRAPH_AXIS`].
    pub path: String,
    /// The values the path takes, one cell each.
    pub values: Vec<toml::Value>,
}

/// The axis path whose values are graphs (`[[axis]] path = "graph"`).
pub const GRAPH_AXIS: &str = "graph";

/// A named cell beside the grid.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExtraCell {
    /// The cell's label.
    pub label: String,
    /// Its agent file.
    pub agent: String,
    /// Its world file (default: one cell per world of the sweep).
    #[serde(default)]
    pub world: Option<String>,
    /// Its graph (default: the sweep's `graph`, else the paper's).
    #[serde(default)]
    pub graph: Option<String>,
    /// Overrides: path (`agent:...`, `world:...`) → value.
    #[serde(default)]
    pub set: BTreeMap<String, toml::Value>,
}

/// A sweep file read and parsed, with its text (for the results and for error lines).
pub type SweepFile = LocatedFile<SweepSpec>;

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn a_sweep_file_parses_with_its_lines() {
        let text = "name = \"t\"\nagents = [\"a.toml\"]\nworlds = [\"w.toml\"]\n\
                    seeds = { from = 3, count = 2 }\ntrials = 2\nsteps = 10\n\
                    [[axis]]\npath = \"agent:sms.initial_q\"\nvalues = [0.0, 1.0]\n";
        let f = SweepFile::parse(Path::new("s.toml"), text.into()).unwrap();
        assert_eq!(f.spec.seeds.get_ref().list(), [3, 4]);
        assert_eq!(f.spec.sample_every, 50);
        let axis = &f.spec.axes[0];
        assert_eq!(f.line_column(axis.span().start).0, 7);
        assert_eq!(axis.get_ref().values.len(), 2);
    }

    #[test]
    fn an_unknown_key_names_its_line() {
        let text = "name = \"t\"\nworlds = []\nseeds = [0]\ntrials = 1\nsteps = 1\nstep = 2\n";
        let e = SweepFile::parse(Path::new("s.toml"), text.into()).unwrap_err();
        assert_eq!(e.line, Some(6), "{e}");
        assert!(e.message.contains("unknown field `step`"), "{e}");
    }
}
