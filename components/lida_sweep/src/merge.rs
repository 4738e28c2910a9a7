//! Merging the databases of a sweep's shards (`lida sweep merge OUT DIR...`): every shard must
//! hold the same sweep file and the same cells (labels, configs, config hashes) as the
//! database merged into; a (cell, seed) pair two databases both hold must have the same rows
//! (all but `elapsed_s`, the wall-clock time, which is the first one's); pairs new to the
//! database are copied with their trials, one transaction per shard. Merging a shard again
//! changes nothing.

use crate::db::{DbError, ResultsDb};
use rusqlite::types::Value;
use rusqlite::{OptionalExtension, params};
use std::path::Path;

/// What merging one shard did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Merged {
    /// Runs the shard holds.
    pub runs: u64,
    /// Of those, the runs the database did not hold yet.
    pub added: u64,
}

/// The run columns two databases must agree on (all but `elapsed_s`).
const RUN_COLUMNS: [&str; 6] = [
    "trials",
    "steps",
    "box_distance_m",
    "box_displacement_m",
    "pusher_avg_reward",
    "metrics",
];

/// The trial columns two databases must agree on (all of them).
const TRIAL_COLUMNS: [&str; 5] = [
    "box_distance_m",
    "box_displacement_m",
    "per_box",
    "pusher_reward",
    "fsm",
];

/// `s.a IS NOT m.a OR s.b IS NOT m.b ...`: a row of the shard `s` unlike its twin `m`.
fn differs(columns: &[&str]) -> String {
    columns
        .iter()
        .map(|c| format!("s.{c} IS NOT m.{c}"))
        .collect::<Vec<_>>()
        .join(" OR ")
}

impl ResultsDb {
    /// Merges the results database at `shard` into this one (see the module docs).
    pub fn merge(&mut self, shard: &Path) -> Result<Merged, DbError> {
        let refuse = |why: String| DbError::NotMergeable {
            shard: shard.to_path_buf(),
            why,
        };
        if !shard.is_file() {
            return Err(refuse("no such file".into()));
        }
        self.conn.execute(
            "ATTACH DATABASE ?1 AS shard",
            params![shard.display().to_string()],
        )?;
        let merged = self.merge_attached().map_err(|e| match e {
            DbError::NotMergeable { why, .. } => refuse(why),
            other => other,
        });
        self.conn.execute("DETACH DATABASE shard", [])?;
        merged
    }

    /// [`Self::merge`] with the shard attached as `shard`.
    fn merge_attached(&mut self) -> Result<Merged, DbError> {
        let fresh = self.check_same_sweep()?;
        self.check_no_clash()?;
        let tx = self.conn.transaction()?;
        if fresh {
            tx.execute(
                "INSERT OR IGNORE INTO main.sweep SELECT key, value FROM shard.sweep",
                [],
            )?;
            tx.execute(&format!("INSERT INTO main.cells {CELLS} shard.cells"), [])?;
        }
        let runs: i64 = tx.query_row("SELECT COUNT(*) FROM shard.runs", [], |r| r.get(0))?;
        let added = tx.execute(
            "INSERT OR IGNORE INTO main.runs(cell, seed, trials, steps, box_distance_m, \
             box_displacement_m, pusher_avg_reward, metrics, elapsed_s) SELECT cell, seed, \
             trials, steps, box_distance_m, box_displacement_m, pusher_avg_reward, metrics, \
             elapsed_s FROM shard.runs",
            [],
        )?;
        tx.execute(
            "INSERT OR IGNORE INTO main.trials(cell, seed, trial, box_distance_m, \
             box_displacement_m, per_box, pusher_reward, fsm) SELECT cell, seed, trial, \
             box_distance_m, box_displacement_m, per_box, pusher_reward, fsm FROM shard.trials",
            [],
        )?;
        let has_codelets: i64 = tx.query_row(
            "SELECT COUNT(*) FROM shard.sqlite_master WHERE type = 'table' AND name = 'codelets'",
            [],
            |r| r.get(0),
        )?;
        if has_codelets > 0 {
            tx.execute(
                "INSERT OR IGNORE INTO main.codelets(cell, seed, trial, codelet, updates) \
                 SELECT cell, seed, trial, codelet, updates FROM shard.codelets",
                [],
            )?;
        }
        tx.commit()?;
        Ok(Merged {
            runs: runs.unsigned_abs(),
            added: added as u64,
        })
    }

    /// Refuses a shard of another sweep file or other cells; whether this database is still
    /// empty (no sweep file yet: it takes the shard's).
    fn check_same_sweep(&self) -> Result<bool, DbError> {
        let file_of = |schema: &str| -> Result<Option<String>, DbError> {
            let sql = format!("SELECT value FROM {schema}.sweep WHERE key = 'file'");
            self.conn
                .query_row(&sql, [], |r| r.get(0))
                .optional()
                .map_err(|_| refuse(NOT_A_SWEEP))
        };
        let theirs = file_of("shard")?.ok_or_else(|| refuse(NOT_A_SWEEP))?;
        let Some(ours) = file_of("main")? else {
            return Ok(true);
        };
        if ours != theirs {
            return Err(refuse("it holds another sweep file than the others"));
        }
        let cells_of = |schema: &str| -> Result<Vec<Vec<Value>>, DbError> {
            let sql = format!("{CELLS} {schema}.cells ORDER BY cell");
            let mut statement = self.conn.prepare(&sql)?;
            let rows = statement.query_map([], |r| (0..6).map(|k| r.get(k)).collect())?;
            Ok(rows.collect::<Result<_, _>>()?)
        };
        if cells_of("main")? != cells_of("shard")? {
            return Err(refuse(
                "its cells (labels, configs, config hashes) are not the others'",
            ));
        }
        Ok(false)
    }

    /// Refuses a shard whose rows of a (cell, seed) pair differ from this database's.
    fn check_no_clash(&self) -> Result<(), DbError> {
        let clash = format!(
            "SELECT s.cell, s.seed FROM shard.runs s JOIN main.runs m USING (cell, seed) \
             WHERE {} UNION SELECT s.cell, s.seed FROM shard.trials s JOIN main.trials m \
             USING (cell, seed, trial) WHERE {} LIMIT 1",
            differs(&RUN_COLUMNS),
            differs(&TRIAL_COLUMNS)
        );
        let clash: Option<(u32, i64)> = self
            .conn
            .query_row(&clash, [], |r| Ok((r.get(0)?, r.get(1)?)))
            .optional()?;
        match clash {
            Some((cell, seed)) => Err(refuse(&format!(
                "its rows of cell {cell} seed {seed} differ from the others' (runs are \
                 deterministic: one of the databases was not written by this sweep)"
            ))),
            None => Ok(()),
        }
    }
}

/// The cells' columns, as a query's head.
const CELLS: &str = "SELECT cell, label, agent, world, overrides, config_hash FROM";

const NOT_A_SWEEP: &str = "not a sweep's results database (no sweep file in it)";

/// A refusal of the shard being merged (its path is filled in by [`ResultsDb::merge`]).
fn refuse(why: &str) -> DbError {
    DbError::NotMergeable {
        shard: Default::default(),
        why: why.to_owned(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::db::tests::{PLAN, cell, outcome};

    /// A database of sweep file `text` with cell `c` (hash `hash`) and the runs of `seeds`.
    fn shard(dir: &Path, name: &str, text: &str, hash: &str, seeds: &[u64]) -> std::path::PathBuf {
        let path = dir.join(name);
        let mut db = ResultsDb::open(&path).unwrap();
        db.record_sweep(Path::new("s.toml"), text, "now").unwrap();
        db.sync_cells(&[(cell("c"), hash.into())], PLAN).unwrap();
        for &seed in seeds {
            db.write_run(0, seed, PLAN, &outcome()).unwrap();
        }
        path
    }

    #[test]
    fn shards_merge_once_and_other_sweeps_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let a = shard(dir.path(), "a.sqlite", "s", "00ff", &[0, 2]);
        let b = shard(dir.path(), "b.sqlite", "s", "00ff", &[1, 2]);
        let mut out = ResultsDb::open(&dir.path().join("out.sqlite")).unwrap();
        assert_eq!(out.merge(&a).unwrap(), Merged { runs: 2, added: 2 });
        assert_eq!(out.merge(&b).unwrap(), Merged { runs: 2, added: 1 });
        assert_eq!(out.merge(&b).unwrap(), Merged { runs: 2, added: 0 });
        assert_eq!(out.done().unwrap().len(), 3);
        let trials: i64 = out
            .conn
            .query_row("SELECT COUNT(*) FROM trials", [], |r| r.get(0))
            .unwrap();
        assert_eq!(trials, 3 * 2);
        let codelets: i64 = out
            .conn
            .query_row("SELECT COUNT(*) FROM codelets", [], |r| r.get(0))
            .unwrap();
        assert_eq!(codelets, 3 * 2 * 2, "every run's codelet rows");
        let other_file = shard(dir.path(), "c.sqlite", "t", "00ff", &[3]);
        let other_cells = shard(dir.path(), "d.sqlite", "s", "0100", &[3]);
        for (path, why) in [
            (&other_file, "another sweep file"),
            (&other_cells, "its cells"),
            (&dir.path().join("none.sqlite"), "no such file"),
        ] {
            let e = out.merge(path).unwrap_err().to_string();
            assert!(
                e.contains(why) && e.contains(&path.display().to_string()),
                "{e}"
            );
        }
        let forged = shard(dir.path(), "e.sqlite", "s", "00ff", &[0]);
        let conn = rusqlite::Connection::open(&forged).unwrap();
        conn.execute("UPDATE trials SET fsm = '{\"x\":1}' WHERE trial = 1", [])
            .unwrap();
        drop(conn);
        let e = out.merge(&forged).unwrap_err().to_string();
        assert!(e.contains("cell 0 seed 0 differ"), "{e}");
        assert_eq!(out.done().unwrap().len(), 3, "nothing of a refused shard");
    }
}
