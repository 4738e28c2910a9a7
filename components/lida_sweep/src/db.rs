//! The results database (`results.sqlite`): the sweep file, the cells, one row per run and one
//! per trial (and, for a graph of several attention codelets, one per trial and codelet: the
//! reward updates its broadcasts cued). A run's rows are written in one transaction, so a sweep killed at any moment
//! leaves whole runs only, and resuming skips the (cell, seed) pairs `runs` holds.

use crate::grid::CellSpec;
use crate::measure::{RunOutcome, RunPlan};
use lida_runtime::RunReport;
use rusqlite::{Connection, OptionalExtension, params};
use std::collections::BTreeSet;
use std::path::Path;

/// The schema, created if missing (the columns `lida report` reads). `lida lab` writes the
/// same tables (`lida_lab::db`).
pub const SCHEMA: &str = "
CREATE TABLE IF NOT EXISTS sweep(key TEXT PRIMARY KEY, value TEXT);
CREATE TABLE IF NOT EXISTS cells(
    cell INTEGER PRIMARY KEY, label TEXT NOT NULL, agent TEXT NOT NULL, world TEXT NOT NULL,
    overrides TEXT NOT NULL, config_hash TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS runs(
    cell INTEGER NOT NULL, seed INTEGER NOT NULL, trials INTEGER, steps INTEGER,
    box_distance_m REAL, box_displacement_m REAL, pusher_avg_reward REAL, metrics TEXT,
    elapsed_s REAL, PRIMARY KEY(cell, seed));
CREATE TABLE IF NOT EXISTS trials(
    cell INTEGER NOT NULL, seed INTEGER NOT NULL, trial INTEGER NOT NULL,
    box_distance_m REAL, box_displacement_m REAL, per_box TEXT, pusher_reward REAL, fsm TEXT,
    PRIMARY KEY(cell, seed, trial));
CREATE TABLE IF NOT EXISTS codelets(
    cell INTEGER NOT NULL, seed INTEGER NOT NULL, trial INTEGER NOT NULL, codelet TEXT NOT NULL,
    updates INTEGER NOT NULL, PRIMARY KEY(cell, seed, trial, codelet));
";

/// What can go wrong with the results database.
#[derive(Debug, thiserror::Error)]
pub enum DbError {
    /// SQLite failed.
    #[error("results database: {0}")]
    Sqlite(#[from] rusqlite::Error),
    /// Encoding a report as JSON failed.
    #[error("results database: encoding a report: {0}")]
    Json(#[from] serde_json::Error),
    /// A cell of the database is not the cell of the sweep file of the same number.
    #[error(
        "cell {cell} (`{label}`) is not what the database ran as cell {cell} (`{was}`, config hash {was_hash}, now {hash}): the sweep file changed; use another --out"
    )]
    CellChanged {
        /// The cell number.
        cell: u32,
        /// Its label now.
        label: String,
        /// Its config hash now.
        hash: String,
        /// The label in the database.
        was: String,
        /// The hash in the database.
        was_hash: String,
    },
    /// Runs in the database have another protocol than the sweep file.
    #[error(
        "the database holds runs of another protocol than {trials} trials × {steps} steps: the sweep file changed; use another --out"
    )]
    ProtocolChanged {
        /// Trials now.
        trials: u32,
        /// Steps now.
        steps: u32,
    },
    /// A seed does not fit SQLite's integers.
    #[error("seed {0} does not fit a 64-bit signed integer")]
    Seed(u64),
    /// A database that cannot be merged into this one (see [`crate::merge`]).
    #[error("cannot merge {}: {why}", shard.display())]
    NotMergeable {
        /// The database refused.
        shard: std::path::PathBuf,
        /// Why.
        why: String,
    },
}

/// A cell's runs so far, summed up (what `lida sweep` prints at its end).
#[derive(Clone, Debug, PartialEq)]
pub struct CellMeans {
    /// The cell's label.
    pub label: String,
    /// Its runs in the database.
    pub runs: u32,
    /// Their mean summed box distance (m).
    pub box_distance_m: Option<f64>,
    /// Their mean pusher's average reward.
    pub pusher_avg_reward: Option<f64>,
}

/// An open results database.
pub struct ResultsDb {
    pub(crate) conn: Connection,
}

impl ResultsDb {
    /// Opens (creating if missing) the database at `path`, with its tables.
    pub fn open(path: &Path) -> Result<Self, DbError> {
        let conn = Connection::open(path)?;
        conn.pragma_update(None, "journal_mode", "WAL")?;
        conn.pragma_update(None, "synchronous", "NORMAL")?;
        conn.busy_timeout(std::time::Duration::from_secs(30))?;
        conn.execute_batch(SCHEMA)?;
        Ok(Self { conn })
    }

    /// Records the sweep file (its text and path; `created` only the first time).
    pub fn record_sweep(&self, path: &Path, text: &str, created: &str) -> Result<(), DbError> {
        let put = "INSERT OR REPLACE INTO sweep(key, value) VALUES (?1, ?2)";
        self.conn.execute(put, params!["file", text])?;
        self.conn
            .execute(put, params!["path", path.display().to_string()])?;
        self.conn.execute(
            "INSERT OR IGNORE INTO sweep(key, value) VALUES ('created', ?1)",
            params![created],
        )?;
        Ok(())
    }

    /// Records the lida version and git revision running the sweep (the newest run's).
    pub fn record_build(&self, version: &str, revision: &str) -> Result<(), DbError> {
        let put = "INSERT OR REPLACE INTO sweep(key, value) VALUES (?1, ?2)";
        self.conn.execute(put, params!["lida_version", version])?;
        self.conn.execute(put, params!["git_revision", revision])?;
        Ok(())
    }

    /// Adds the cells the database lacks; refuses a cell whose config hash differs from the
    /// database's, and runs of another protocol.
    pub fn sync_cells(
        &mut self,
        cells: &[(CellSpec, String)],
        plan: RunPlan,
    ) -> Result<(), DbError> {
        let other: i64 = self.conn.query_row(
            "SELECT COUNT(*) FROM runs WHERE trials != ?1 OR steps != ?2",
            params![plan.trials, plan.steps],
            |r| r.get(0),
        )?;
        if other > 0 {
            return Err(DbError::ProtocolChanged {
                trials: plan.trials,
                steps: plan.steps,
            });
        }
        let tx = self.conn.transaction()?;
        for (cell, hash) in cells {
            let was: Option<(String, String)> = tx
                .query_row(
                    "SELECT label, config_hash FROM cells WHERE cell = ?1",
                    params![cell.cell],
                    |r| Ok((r.get(0)?, r.get(1)?)),
                )
                .optional()?;
            match was {
                Some((was, was_hash)) if was_hash != *hash || was != cell.label => {
                    return Err(DbError::CellChanged {
                        cell: cell.cell,
                        label: cell.label.clone(),
                        hash: hash.clone(),
                        was,
                        was_hash,
                    });
                }
                Some(_) => {}
                None => {
                    tx.execute(
                        "INSERT INTO cells(cell, label, agent, world, overrides, config_hash) \
                         VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
                        params![
                            cell.cell,
                            cell.label,
                            cell.agent,
                            cell.world,
                            cell.overrides_json(),
                            hash
                        ],
                    )?;
                }
            }
        }
        tx.commit()?;
        Ok(())
    }

    /// The (cell, seed) pairs already run.
    pub fn done(&self) -> Result<BTreeSet<(u32, u64)>, DbError> {
        let mut statement = self.conn.prepare("SELECT cell, seed FROM runs")?;
        let rows = statement.query_map([], |r| Ok((r.get::<_, u32>(0)?, r.get::<_, i64>(1)?)))?;
        let mut done = BTreeSet::new();
        for row in rows {
            let (cell, seed) = row?;
            // Seeds are written from u64s below 2^63 (see `write_run`).
            done.insert((cell, seed.cast_unsigned()));
        }
        Ok(done)
    }

    /// Per cell, in cell order: its label, its runs so far, and their mean box distance and
    /// mean pusher's average reward (none without runs).
    pub fn cell_means(&self) -> Result<Vec<CellMeans>, DbError> {
        let mut statement = self.conn.prepare(
            "SELECT label, COUNT(seed), AVG(box_distance_m), AVG(pusher_avg_reward) \
             FROM cells LEFT JOIN runs USING (cell) GROUP BY cell ORDER BY cell",
        )?;
        let rows = statement.query_map([], |r| {
            Ok(CellMeans {
                label: r.get(0)?,
                runs: r.get(1)?,
                box_distance_m: r.get(2)?,
                pusher_avg_reward: r.get(3)?,
            })
        })?;
        Ok(rows.collect::<Result<_, _>>()?)
    }

    /// Every run's report, by cell then seed.
    pub fn reports(&self) -> Result<Vec<(u32, u64, RunReport)>, DbError> {
        let mut statement = self
            .conn
            .prepare("SELECT cell, seed, metrics FROM runs ORDER BY cell, seed")?;
        let rows = statement.query_map([], |r| {
            Ok((
                r.get::<_, u32>(0)?,
                r.get::<_, i64>(1)?,
                r.get::<_, String>(2)?,
            ))
        })?;
        let mut reports = Vec::new();
        for row in rows {
            let (cell, seed, metrics) = row?;
            reports.push((cell, seed.cast_unsigned(), serde_json::from_str(&metrics)?));
        }
        Ok(reports)
    }

    /// Writes a run's row and its trials' rows in one transaction.
    pub fn write_run(
        &mut self,
        cell: u32,
        seed: u64,
        plan: RunPlan,
        outcome: &RunOutcome,
    ) -> Result<(), DbError> {
        let seed = i64::try_from(seed).map_err(|_| DbError::Seed(seed))?;
        let report = &outcome.report;
        let distance: f64 = report.trials.iter().map(|t| t.metrics.box_distance_m).sum();
        let displacement: f64 = report
            .trials
            .iter()
            .map(|t| t.metrics.box_displacement_m)
            .sum();
        let tx = self.conn.transaction()?;
        tx.execute(
            "INSERT INTO runs(cell, seed, trials, steps, box_distance_m, box_displacement_m, \
             pusher_avg_reward, metrics, elapsed_s) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9)",
            params![
                cell,
                seed,
                plan.trials,
                plan.steps,
                distance,
                displacement,
                report.tracked_avg_reward(),
                serde_json::to_string(report)?,
                outcome.elapsed_s
            ],
        )?;
        for (k, trial) in report.trials.iter().enumerate() {
            let per_box: serde_json::Map<String, serde_json::Value> = outcome
                .boxes
                .iter()
                .cloned()
                .zip(trial.metrics.per_box_distance_m.iter().map(|&d| d.into()))
                .collect();
            let fsm = outcome.fsm.get(k).map(serde_json::to_string).transpose()?;
            tx.execute(
                "INSERT INTO trials(cell, seed, trial, box_distance_m, box_displacement_m, \
                 per_box, pusher_reward, fsm) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)",
                params![
                    cell,
                    seed,
                    trial.trial,
                    trial.metrics.box_distance_m,
                    trial.metrics.box_displacement_m,
                    serde_json::Value::Object(per_box).to_string(),
                    trial.tracked_reward_sum,
                    fsm.unwrap_or_else(|| "{}".into())
                ],
            )?;
        }
        for (trial, codelets) in report.trials.iter().zip(&outcome.codelets) {
            for (codelet, &updates) in codelets {
                let updates = i64::try_from(updates).unwrap_or(i64::MAX);
                tx.execute(
                    "INSERT INTO codelets(cell, seed, trial, codelet, updates) \
                     VALUES (?1, ?2, ?3, ?4, ?5)",
                    params![cell, seed, trial.trial, codelet, updates],
                )?;
            }
        }
        tx.commit()?;
        Ok(())
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::grid::CellSpec;
    use lida_runtime::TrialReport;
    use std::collections::BTreeMap;

    pub(crate) const PLAN: RunPlan = RunPlan {
        trials: 2,
        steps: 10,
        sample_every: 5,
    };

    pub(crate) fn cell(label: &str) -> CellSpec {
        CellSpec {
            cell: 0,
            label: label.into(),
            agent: "a.toml".into(),
            world: "w.toml".into(),
            overrides: Vec::new(),
            offset: 0,
            graph: None,
            graph_offset: 0,
        }
    }

    pub(crate) fn outcome() -> RunOutcome {
        let trial = |k: u32| {
            let mut t = TrialReport {
                trial: k,
                metrics: Default::default(),
                tracked_reward_sum: 1.5,
                steps: 10,
            };
            t.metrics.box_distance_m = 0.25 * f64::from(k + 1);
            t.metrics.per_box_distance_m = vec![t.metrics.box_distance_m];
            t
        };
        RunOutcome {
            report: RunReport {
                trials: vec![trial(0), trial(1)],
                tracked_reward_curve: vec![0.1, 0.2, 0.3, 0.4],
                tracked_reward_sum: 3.0,
                steps_run: 20,
                reward_updates: 20,
                broadcasts: 22,
                missed_updates: 0,
                dropped_messages: 0,
                codelet_wins: BTreeMap::new(),
                param_changes: Vec::new(),
            },
            fsm: vec![BTreeMap::new(), BTreeMap::new()],
            codelets: vec![
                BTreeMap::from([("a".into(), 6), ("b".into(), 4)]),
                BTreeMap::from([("a".into(), 10), ("b".into(), 0)]),
            ],
            boxes: vec!["b".into()],
            elapsed_s: 0.01,
        }
    }

    #[test]
    fn a_written_run_is_done_after_reopening_and_a_changed_cell_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("results.sqlite");
        let mut db = ResultsDb::open(&path).unwrap();
        db.sync_cells(&[(cell("c"), "00ff".into())], PLAN).unwrap();
        db.write_run(0, 7, PLAN, &outcome()).unwrap();
        drop(db);
        let mut db = ResultsDb::open(&path).unwrap();
        db.sync_cells(&[(cell("c"), "00ff".into())], PLAN).unwrap();
        assert_eq!(db.done().unwrap(), BTreeSet::from([(0, 7)]));
        let (distance, reward): (f64, f64) = db
            .conn
            .query_row(
                "SELECT box_distance_m, pusher_avg_reward FROM runs",
                [],
                |r| Ok((r.get(0)?, r.get(1)?)),
            )
            .unwrap();
        assert_eq!((distance, reward), (0.75, 3.0 / 20.0));
        let per_box: String = db
            .conn
            .query_row("SELECT per_box FROM trials WHERE trial = 1", [], |r| {
                r.get(0)
            })
            .unwrap();
        assert_eq!(per_box, r#"{"b":0.5}"#);
        let cued: i64 = db
            .conn
            .query_row(
                "SELECT SUM(updates) FROM codelets WHERE codelet = 'a'",
                [],
                |r| r.get(0),
            )
            .unwrap();
        assert_eq!(cued, 16);
        let means = db.cell_means().unwrap();
        assert_eq!(means.len(), 1);
        assert_eq!((means[0].runs, means[0].box_distance_m), (1, Some(0.75)));
        assert_eq!(db.reports().unwrap(), [(0, 7, outcome().report)]);
        assert!(
            db.write_run(0, 7, PLAN, &outcome()).is_err(),
            "a run is written once"
        );
        let changed = db.sync_cells(&[(cell("c"), "0100".into())], PLAN);
        assert!(matches!(changed, Err(DbError::CellChanged { cell: 0, .. })));
        let longer = RunPlan { steps: 20, ..PLAN };
        let changed = db.sync_cells(&[(cell("c"), "00ff".into())], longer);
        assert!(matches!(
            changed,
            Err(DbError::ProtocolChanged { steps: 20, .. })
        ));
    }
}
