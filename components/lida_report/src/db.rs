//! Reading a sweep's `results.sqlite`: its cells, every run's metrics and every trial's. The
//! schema is `lida_sweep`'s (`cells`, `runs`, `trials`, `sweep`); the report only reads it.

use crate::ReportError;
use rusqlite::{Connection, OpenFlags};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;

/// One cell of the grid.
#[derive(Clone, Debug, PartialEq)]
pub struct Cell {
    /// Its number.
    pub cell: i64,
    /// Its label (`dynamic`, `dynamic sms.learning_rate.params.theta=0.01`, ...).
    pub label: String,
    /// The overrides that make it (path → value).
    pub overrides: BTreeMap<String, Value>,
    /// Its runs, in seed order.
    pub runs: Vec<Run>,
}

/// One run's numbers.
#[derive(Clone, Debug, PartialEq)]
pub struct Run {
    /// Its seed.
    pub seed: i64,
    /// The run's metrics by name (`box_distance_m`, `box_displacement_m`, `pusher_avg_reward`).
    pub metrics: BTreeMap<&'static str, f64>,
    /// The pusher's average reward so far at each sample of the run (paper Fig. 5).
    pub reward_curve: Vec<f64>,
    /// Per trial: box distance (m).
    pub trial_distance: Vec<f64>,
    /// Per trial: per FSM, the mean β of its updates.
    pub trial_beta: Vec<BTreeMap<String, f64>>,
    /// A free-run launch's steps missed per component (`free_run.<component>.missed` of the
    /// run's metrics JSON, written by experiments/freerun.py); empty for other runs.
    pub missed: BTreeMap<String, f64>,
    /// A graph of several attention codelets: per codelet, the reward updates its broadcasts
    /// cued over the run (the `codelets` table); empty for other runs.
    pub codelet_updates: BTreeMap<String, u64>,
}

/// The run metrics every report covers, in order, as the `runs` table names them.
pub const METRICS: [&str; 3] = ["box_distance_m", "box_displacement_m", "pusher_avg_reward"];

/// Reads every cell with its runs and trials (cells in number order, runs by seed).
pub fn read(path: &Path) -> Result<Vec<Cell>, ReportError> {
    let db = Connection::open_with_flags(path, OpenFlags::SQLITE_OPEN_READ_ONLY)
        .map_err(|e| ReportError::db(path, e))?;
    let mut cells = read_cells(&db).map_err(|e| ReportError::db(path, e))?;
    let mut runs = read_runs(&db).map_err(|e| ReportError::db(path, e))?;
    let mut trials = read_trials(&db).map_err(|e| ReportError::db(path, e))?;
    let mut codelets = read_codelets(&db).map_err(|e| ReportError::db(path, e))?;
    for cell in &mut cells {
        cell.runs = runs.remove(&cell.cell).unwrap_or_default();
        for run in &mut cell.runs {
            run.codelet_updates = codelets.remove(&(cell.cell, run.seed)).unwrap_or_default();
            if let Some((distance, beta)) = trials.remove(&(cell.cell, run.seed)) {
                (run.trial_distance, run.trial_beta) = (distance, beta);
            }
        }
    }
    if cells.iter().all(|c| c.runs.is_empty()) {
        return Err(ReportError::Empty(path.to_owned()));
    }
    Ok(cells)
}

fn read_cells(db: &Connection) -> rusqlite::Result<Vec<Cell>> {
    let mut query = db.prepare("SELECT cell, label, overrides FROM cells ORDER BY cell")?;
    let rows = query.query_map([], |row| {
        let overrides: String = row.get(2)?;
        Ok(Cell {
            cell: row.get(0)?,
            label: row.get(1)?,
            overrides: serde_json::from_str(&overrides).unwrap_or_default(),
            runs: Vec::new(),
        })
    })?;
    rows.collect()
}

fn read_runs(db: &Connection) -> rusqlite::Result<BTreeMap<i64, Vec<Run>>> {
    let columns = METRICS.join(", ");
    let sql = format!("SELECT cell, seed, {columns}, metrics FROM runs ORDER BY cell, seed");
    let mut query = db.prepare(&sql)?;
    let mut out: BTreeMap<i64, Vec<Run>> = BTreeMap::new();
    let mut rows = query.query([])?;
    while let Some(row) = rows.next()? {
        let mut metrics = BTreeMap::new();
        for (i, name) in METRICS.iter().enumerate() {
            let value: Option<f64> = row.get(2 + i)?;
            metrics.insert(*name, value.unwrap_or(f64::NAN));
        }
        let report: Option<String> = row.get(2 + METRICS.len())?;
        let report = report.and_then(|r| serde_json::from_str::<Value>(&r).ok());
        let reward_curve = report
            .as_ref()
            .and_then(|r| serde_json::from_value(r["tracked_reward_curve"].clone()).ok())
            .unwrap_or_default();
        let missed = report.as_ref().map(missed_of).unwrap_or_default();
        out.entry(row.get(0)?).or_default().push(Run {
            seed: row.get(1)?,
            metrics,
            reward_curve,
            trial_distance: Vec::new(),
            trial_beta: Vec::new(),
            missed,
            codelet_updates: BTreeMap::new(),
        });
    }
    Ok(out)
}

/// `free_run.<component>.missed` of a run's metrics JSON.
fn missed_of(report: &Value) -> BTreeMap<String, f64> {
    report["free_run"]
        .as_object()
        .map(|o| {
            o.iter()
                .filter_map(|(c, v)| Some((c.clone(), v["missed"].as_f64()?)))
                .collect()
        })
        .unwrap_or_default()
}

/// Per (cell, seed), per codelet, the reward updates its broadcasts cued (none in a database
/// written before sweeps took graphs, which has no `codelets` table).
fn read_codelets(db: &Connection) -> rusqlite::Result<BTreeMap<(i64, i64), BTreeMap<String, u64>>> {
    let mut out: BTreeMap<(i64, i64), BTreeMap<String, u64>> = BTreeMap::new();
    let exists: i64 = db.query_row(
        "SELECT COUNT(*) FROM sqlite_master WHERE type = 'table' AND name = 'codelets'",
        [],
        |r| r.get(0),
    )?;
    if exists == 0 {
        return Ok(out);
    }
    let mut query = db.prepare(
        "SELECT cell, seed, codelet, SUM(updates) FROM codelets GROUP BY cell, seed, codelet",
    )?;
    let mut rows = query.query([])?;
    while let Some(row) = rows.next()? {
        let updates: i64 = row.get(3)?;
        out.entry((row.get(0)?, row.get(1)?))
            .or_default()
            .insert(row.get(2)?, updates.unsigned_abs());
    }
    Ok(out)
}

type Trials = BTreeMap<(i64, i64), (Vec<f64>, Vec<BTreeMap<String, f64>>)>;

fn read_trials(db: &Connection) -> rusqlite::Result<Trials> {
    let mut query = db
        .prepare("SELECT cell, seed, box_distance_m, fsm FROM trials ORDER BY cell, seed, trial")?;
    let mut out: Trials = BTreeMap::new();
    let mut rows = query.query([])?;
    while let Some(row) = rows.next()? {
        let distance: Option<f64> = row.get(2)?;
        let fsm: Option<String> = row.get(3)?;
        let beta = fsm
            .and_then(|f| serde_json::from_str::<BTreeMap<String, Value>>(&f).ok())
            .unwrap_or_default()
            .into_iter()
            .filter_map(|(name, v)| v["mean_beta"].as_f64().map(|b| (name, b)))
            .collect();
        let entry = out.entry((row.get(0)?, row.get(1)?)).or_default();
        entry.0.push(distance.unwrap_or(f64::NAN));
        entry.1.push(beta);
    }
    Ok(out)
}
