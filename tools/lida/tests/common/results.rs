//! Reading a sweep's `results.sqlite` back in the tests that compare databases.

use rusqlite::types::Value;
use rusqlite::{Connection, OpenFlags};
use std::path::Path;

/// The rows of the runs (all but the wall-clock time), trials and cells, in order: what two
/// sweeps of the same file must agree on.
pub const SAME_ROWS: [&str; 3] = [
    "SELECT cell, seed, trials, steps, box_distance_m, box_displacement_m, \
     pusher_avg_reward, metrics FROM runs ORDER BY cell, seed",
    "SELECT * FROM trials ORDER BY cell, seed, trial",
    "SELECT * FROM cells ORDER BY cell",
];

/// Every row of `sql` in the database at `db`.
pub fn rows(db: &Path, sql: &str) -> Vec<Vec<Value>> {
    let conn = Connection::open_with_flags(db, OpenFlags::SQLITE_OPEN_READ_ONLY).unwrap();
    let mut statement = conn.prepare(sql).unwrap();
    let columns = statement.column_count();
    statement
        .query_map([], |r| (0..columns).map(|k| r.get::<_, Value>(k)).collect())
        .unwrap()
        .map(Result::unwrap)
        .collect()
}
