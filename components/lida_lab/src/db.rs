//! The lab's results database: `results.sqlite` with the tables of `lida sweep`'s
//! (`lida_sweep::db::SCHEMA`), so that `lida report` reads both. The `sweep` table says
//! `kind = lab` and holds the task file; `cells` are the plan's cells (label, policy as the
//! `agent`, condition as the `world`, the setting as `overrides`); each run's row holds its
//! [`Outcome`] as JSON in `metrics` (the box-task columns stay empty). A run is written in one
//! transaction, so a killed lab keeps whole runs only and resumes by skipping them.

use crate::plan::Plan;
use crate::tasks::Outcome;
use rusqlite::{Connection, OpenFlags, OptionalExtension, params};
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// What can go wrong with the lab's database.
#[derive(Debug, thiserror::Error)]
pub enum LabDbError {
    /// SQLite failed.
    #[error("results database: {0}")]
    Sqlite(#[from] rusqlite::Error),
    /// JSON failed.
    #[error("results database: {0}")]
    Json(#[from] serde_json::Error),
    /// The database holds another sweep or another task file.
    #[error("the results database holds {0}, not this task file: use another --out")]
    Other(String),
}

/// An open lab database.
pub struct LabDb {
    conn: Connection,
}

/// The value the `sweep` table's `kind` has in a lab database.
pub const KIND: &str = "lab";

impl LabDb {
    /// Opens (creating) the database at `path`.
    pub fn open(path: &Path) -> Result<Self, LabDbError> {
        let conn = Connection::open(path)?;
        conn.pragma_update(None, "journal_mode", "WAL")?;
        conn.pragma_update(None, "synchronous", "NORMAL")?;
        conn.busy_timeout(std::time::Duration::from_secs(30))?;
        conn.execute_batch(lida_sweep::db::SCHEMA)?;
        Ok(Self { conn })
    }

    /// Records the task file and the cells; refuses a database of another file.
    pub fn record(&mut self, plan: &Plan, created: &str) -> Result<(), LabDbError> {
        let get = |key: &str| -> rusqlite::Result<Option<String>> {
            self.conn
                .query_row("SELECT value FROM sweep WHERE key = ?1", [key], |r| {
                    r.get(0)
                })
                .optional()
        };
        match (get("kind")?, get("file")?) {
            (Some(kind), _) if kind != KIND => {
                return Err(LabDbError::Other(format!("a `{kind}`")));
            }
            (None, Some(_)) => return Err(LabDbError::Other("a sweep".into())),
            (_, Some(file)) if file != plan.file.text => {
                return Err(LabDbError::Other("another task file's runs".into()));
            }
            _ => {}
        }
        let tx = self.conn.transaction()?;
        let put = "INSERT OR REPLACE INTO sweep(key, value) VALUES (?1, ?2)";
        tx.execute(put, params!["kind", KIND])?;
        tx.execute(put, params!["file", plan.file.text])?;
        tx.execute(put, params!["path", plan.file.path.display().to_string()])?;
        tx.execute(
            "INSERT OR IGNORE INTO sweep(key, value) VALUES ('created', ?1)",
            params![created],
        )?;
        for cell in plan.cells() {
            let p = &plan.policies[cell.policy];
            let overrides = serde_json::json!({
                "policy": p.entry.policy,
                "params": plan.config(cell.policy, cell.setting).params,
                "condition": plan.conditions[cell.condition].values,
            });
            let hash = format!(
                "{:016x}",
                lida_sweep::fnv1a64(overrides.to_string().as_bytes())
            );
            tx.execute(
                "INSERT OR IGNORE INTO cells(cell, label, agent, world, overrides, config_hash) \
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
                params![
                    cell.id,
                    plan.cell_label(&cell),
                    p.label,
                    plan.conditions[cell.condition].label,
                    overrides.to_string(),
                    hash
                ],
            )?;
        }
        tx.commit()?;
        Ok(())
    }

    /// The (cell, seed) pairs already run.
    pub fn done(&self) -> Result<BTreeSet<(u32, u64)>, LabDbError> {
        Ok(self.outcomes()?.into_keys().collect())
    }

    /// Writes one run's row.
    pub fn write(
        &mut self,
        cell: u32,
        seed: u64,
        length: u32,
        outcome: &Outcome,
        elapsed_s: f64,
    ) -> Result<(), LabDbError> {
        let tx = self.conn.transaction()?;
        tx.execute(
            "INSERT INTO runs(cell, seed, trials, steps, metrics, elapsed_s) VALUES (?1, ?2, ?3, 1, ?4, ?5)",
            params![cell, seed as i64, length, serde_json::to_string(outcome)?, elapsed_s],
        )?;
        tx.commit()?;
        Ok(())
    }

    /// Every run's outcome by (cell, seed).
    pub fn outcomes(&self) -> Result<BTreeMap<(u32, u64), Outcome>, LabDbError> {
        read_outcomes(&self.conn)
    }
}

fn read_outcomes(conn: &Connection) -> Result<BTreeMap<(u32, u64), Outcome>, LabDbError> {
    let mut query = conn.prepare("SELECT cell, seed, metrics FROM runs")?;
    let mut rows = query.query([])?;
    let mut out = BTreeMap::new();
    while let Some(row) = rows.next()? {
        let (cell, seed, text): (u32, i64, String) = (row.get(0)?, row.get(1)?, row.get(2)?);
        out.insert((cell, seed.cast_unsigned()), decode(&text)?);
    }
    Ok(out)
}

/// An outcome from its JSON, where a missing measure (JSON `null`, NaN when written) is NaN.
fn decode(text: &str) -> Result<Outcome, serde_json::Error> {
    let value: serde_json::Value = serde_json::from_str(text)?;
    let numbers = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
    let scores = value["scores"]
        .as_object()
        .map(|m| m.iter().map(|(k, v)| (k.clone(), numbers(v))).collect())
        .unwrap_or_default();
    let curves = value["curves"]
        .as_object()
        .map(|m| {
            m.iter()
                .map(|(k, v)| {
                    (
                        k.clone(),
                        v.as_array()
                            .map(|a| a.iter().map(numbers).collect())
                            .unwrap_or_default(),
                    )
                })
                .collect()
        })
        .unwrap_or_default();
    let failed = value["failed"].as_str().map(str::to_owned);
    Ok(Outcome {
        scores,
        curves,
        failed,
    })
}

/// A lab database read back: the task file's path and text, and every run's outcome; `None`
/// if the database at `path` is not a lab's.
pub type Stored = (String, String, BTreeMap<(u32, u64), Outcome>);

/// Reads the lab database at `path` (read-only), or `None` if it is not a lab's.
pub fn read(path: &Path) -> Result<Option<Stored>, LabDbError> {
    let conn = Connection::open_with_flags(path, OpenFlags::SQLITE_OPEN_READ_ONLY)?;
    let get = |key: &str| -> rusqlite::Result<Option<String>> {
        conn.query_row("SELECT value FROM sweep WHERE key = ?1", [key], |r| {
            r.get(0)
        })
        .optional()
    };
    if get("kind")?.as_deref() != Some(KIND) {
        return Ok(None);
    }
    let (file, text) = (
        get("path")?.unwrap_or_default(),
        get("file")?.unwrap_or_default(),
    );
    Ok(Some((file, text, read_outcomes(&conn)?)))
}
