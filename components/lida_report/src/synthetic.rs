//! A synthetic `results.sqlite` of any size, for measuring the report (`lida bench --report`)
//! without running a sweep first: the schema `lida sweep` writes, cells named after the
//! paper's six conditions and then `c6`, `c7`, ... along a θ axis, normal box distances, random
//! reward curves and per-trial β.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rusqlite::Connection;
use std::path::Path;

/// The tables `lida sweep` writes (the report reads `cells`, `runs` and `trials`).
pub const SCHEMA: &str = "
CREATE TABLE sweep(key TEXT PRIMARY KEY, value TEXT);
CREATE TABLE cells(cell INTEGER PRIMARY KEY, label TEXT NOT NULL, agent TEXT NOT NULL,
    world TEXT NOT NULL, overrides TEXT NOT NULL, config_hash TEXT NOT NULL);
CREATE TABLE runs(cell INTEGER NOT NULL, seed INTEGER NOT NULL, trials INTEGER, steps INTEGER,
    box_distance_m REAL, box_displacement_m REAL, pusher_avg_reward REAL, metrics TEXT,
    elapsed_s REAL, PRIMARY KEY(cell, seed));
CREATE TABLE trials(cell INTEGER NOT NULL, seed INTEGER NOT NULL, trial INTEGER NOT NULL,
    box_distance_m REAL, box_displacement_m REAL, per_box TEXT, pusher_reward REAL, fsm TEXT,
    PRIMARY KEY(cell, seed, trial));
";

const PAPER: [&str; 6] = [
    "random",
    "handcoded",
    "constant_0.1",
    "constant_0.5",
    "constant_0.9",
    "dynamic",
];
const THETAS: [f64; 7] = [0.0, 1e-4, 1e-3, 1e-2, 0.1, 1.0, 10.0];

/// Writes `cells` × `seeds` runs of 10 trials to a new database at `path`.
pub fn write(path: &Path, cells: usize, seeds: usize, seed: u64) -> rusqlite::Result<()> {
    let mut db = Connection::open(path)?;
    db.execute_batch(SCHEMA)?;
    let tx = db.transaction()?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for cell in 0..cells {
        let (label, overrides) = match PAPER.get(cell) {
            Some(name) => (name.to_string(), "{}".to_owned()),
            None => {
                let theta = THETAS[(cell - PAPER.len()) % THETAS.len()];
                let o = format!("{{\"agent:sms.learning_rate.params.theta\": {theta:?}}}");
                (format!("c{cell}"), o)
            }
        };
        tx.execute(
            "INSERT INTO cells VALUES (?1, ?2, 'agent.toml', 'world.toml', ?3, 'synthetic')",
            (cell as i64, label, overrides),
        )?;
        for s in 0..seeds {
            let d: f64 = 1.0 + 0.1 * cell as f64 + rng.random_range(-0.5..0.5);
            let curve: Vec<f64> = (0..50).map(|_| rng.random::<f64>()).collect();
            let metrics = serde_json::json!({ "tracked_reward_curve": curve }).to_string();
            tx.execute(
                "INSERT INTO runs VALUES (?1, ?2, 10, 500, ?3, ?4, -0.1, ?5, 0.1)",
                (cell as i64, s as i64, d, d / 2.0, metrics),
            )?;
            for trial in 0..10_i64 {
                let (b1, b2): (f64, f64) = (rng.random(), rng.random());
                let fsm = serde_json::json!({
                    "pusher": { "mean_beta": b1, "n": 1, "s": 0, "occupancy": 0.5 },
                    "finder": { "mean_beta": b2, "n": 1, "s": 0, "occupancy": 0.5 },
                });
                tx.execute(
                    "INSERT INTO trials VALUES (?1, ?2, ?3, ?4, ?4, '{}', 0.0, ?5)",
                    (cell as i64, s as i64, trial, d / 10.0, fsm.to_string()),
                )?;
            }
        }
    }
    tx.commit()
}
