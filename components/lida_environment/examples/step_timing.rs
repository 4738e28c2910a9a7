//! Rough timing of one sensory cycle (`sense` + `apply`) in the paper arena.
//!
//! `cargo run --release -p lida_environment --example step_timing`

use std::time::Instant;

use lida_core::Stamp;
use lida_core::config::WorldConfig;
use lida_environment::World;

fn main() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../world_configs/paper_arena.toml"
    );
    let text = std::fs::read_to_string(path).expect("paper_arena.toml");
    let config: WorldConfig = toml::from_str(&text).expect("valid world config");
    let mut world = World::new(&config).expect("world builds");
    let stamp = Stamp::default();
    // Forward-heavy pattern that reaches and pushes boxes and walls.
    let pattern = [0, 0, 0, 0, 1, 0, 0, 3, 0, 2, 0, 0, 4];
    let trials = 20;
    let steps = 500;
    let mut bits = 0u64;
    let start = Instant::now();
    for _ in 0..trials {
        world.reset();
        for i in 0..steps {
            bits = bits
                .wrapping_mul(31)
                .wrapping_add(world.sense(stamp.clone()).body.bits.0);
            world
                .apply(pattern[i % pattern.len()])
                .expect("valid command");
        }
    }
    let elapsed = start.elapsed();
    let cycles = trials * steps;
    println!(
        "{cycles} cycles in {elapsed:?}: {:.1} us per sense+apply (checksum {bits:x}, metrics {:?})",
        elapsed.as_secs_f64() * 1e6 / cycles as f64,
        world.metrics()
    );
    let start = Instant::now();
    for _ in 0..cycles {
        bits = bits
            .wrapping_mul(31)
            .wrapping_add(world.sense(stamp.clone()).body.bits.0);
    }
    println!(
        "sense alone: {:.2} us ({bits:x})",
        start.elapsed().as_secs_f64() * 1e6 / cycles as f64
    );
    let start = Instant::now();
    for _ in 0..100 {
        world.reset();
    }
    println!(
        "reset: {:.1} us",
        start.elapsed().as_secs_f64() * 1e6 / 100.0
    );
}
