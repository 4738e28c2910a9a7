//! The world schema walked field by field. At a58068f world ranges lived in three tables that
//! disagreed (`fov_deg`/`near_m` > 0 in one, ≥ 0 in another; `forward_speed` ≥ 0 or merely
//! finite; `turn_deg` within ±180 or merely finite), and a field a `set` could change but
//! `Scene::retune` did not know changed nothing mid-trial. Here every field's out-of-range
//! value is refused in the same words from a world file, `World::new`, a sweep axis, an
//! `[[event]]` and a `[[regime]]`, and every settable field set mid-trial changes what the
//! running world uses.

mod common;

use lida_config::Override;
use lida_core::Stamp;
use lida_core::config::schema::{FIELDS, Field, Kind, List, Range, out_of_range};
use lida_core::config::{EventConfig, EventTime, RegimeConfig, SetValue, WorldConfig, check_world};
use lida_environment::{World, WorldError};
use std::collections::BTreeMap;

/// The paper's arena with one inside wall, so that every list has an item; and its file.
fn world() -> (WorldConfig, tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("walled.toml");
    std::fs::write(
        &file,
        "extends = \"paper_arena.toml\"\n\n[[wall]]\nx = 1.0\ny = 1.0\nwidth = 0.1\nheight = 0.1\n",
    )
    .unwrap();
    let world = lida_config::load_world(&file).unwrap();
    lida_config::validate_world(&world).unwrap();
    (world.config, dir, file)
}

/// A value out of `range`.
fn bad(range: Range) -> f64 {
    match range {
        Range::Positive => -1.0,
        Range::NonNegative => -0.5,
        Range::Finite => f64::INFINITY,
        Range::Probability => 1.5,
        Range::HalfTurn => 200.0,
        Range::HalfArc => 0.0,
        Range::AtLeast(min) => f64::from(min) - 1.0,
    }
}

/// The override (sweep axis) path of item 0 of `field`: `box.0.mass`.
fn axis_path(field: &Field) -> String {
    match field.list {
        List::Fixed => field.name.to_owned(),
        _ => field.config_path(0).replace("[0]", ".0"),
    }
}

fn axis_value(range: Range, value: f64) -> toml::Value {
    match range {
        Range::AtLeast(_) => toml::Value::Integer(value as i64),
        _ => toml::Value::Float(value),
    }
}

#[test]
fn every_out_of_range_value_is_refused_the_same_way_from_every_source() {
    let (base, _dir, file) = world();
    let mut walked = 0;
    for field in FIELDS {
        let Kind::Number(range) = field.kind else {
            continue;
        };
        assert!(
            field.items(&base) > 0,
            "{}: the world has an item",
            field.name
        );
        let value = bad(range);
        let words = out_of_range(range, value);
        // A world file (as validated) and World::new's guard.
        let mut w = base.clone();
        field.write(&mut w, 0, value);
        let e = check_world(&w).expect_err(&field.config_path(0));
        assert_eq!(e.path, field.config_path(0));
        assert_eq!(e.message, words, "{}", field.config_path(0));
        match World::new(&w) {
            Err(WorldError::Invalid(guard)) => assert_eq!(guard, e),
            Err(other) => panic!("{}: World::new gave {other:?}", field.name),
            Ok(_) => panic!("{}: World::new took it", field.name),
        }
        // A sweep axis: an override of the file's table.
        let axis = Override::new(axis_path(field), axis_value(range, value));
        let loaded = lida_config::load_world_with(&file, &[axis]).unwrap();
        let e = lida_config::validate_world(&loaded).expect_err(&axis_path(field));
        assert!(e.message.ends_with(&words), "{}: {e}", axis_path(field));
        if field.settable() {
            let path = field.set_path("*");
            let set = BTreeMap::from([(path.clone(), SetValue::Number(value))]);
            let mut w = base.clone();
            w.events.push(EventConfig {
                at: EventTime {
                    trial: 1,
                    step: None,
                },
                set: set.clone(),
            });
            let e = check_world(&w).expect_err(&path);
            assert_eq!(e.message, format!("`{path}` {words}"), "event {path}");
            let mut w = base.clone();
            w.regimes.push(RegimeConfig {
                name: "bad".into(),
                block_steps: 10,
                stay_probability: 0.5,
                set,
            });
            let e = check_world(&w).expect_err(&path);
            assert_eq!(e.message, format!("`{path}` {words}"), "regime {path}");
        }
        walked += 1;
    }
    assert!(walked >= 40, "walked {walked} number fields");
}

/// An in-range value of `field` other than `now`.
fn other(field: &Field, now: f64) -> f64 {
    match field.kind {
        Kind::Bool => f64::from(u8::from(now == 0.0)),
        Kind::Number(Range::Probability) => {
            if now < 0.5 {
                0.75
            } else {
                0.25
            }
        }
        Kind::Number(Range::HalfTurn) => {
            if now > 90.0 {
                now - 45.0
            } else {
                now + 45.0
            }
        }
        Kind::Number(_) => now * 2.0 + 0.5,
    }
}

#[test]
fn every_settable_field_set_mid_trial_changes_what_the_world_uses() {
    let (base, _dir, _) = world();
    let mut walked = 0;
    for field in FIELDS.iter().filter(|f| f.settable()) {
        let item = match field.list {
            List::Fixed => field.name.to_owned(),
            list => field.set_path(list.names(&base)[0]),
        };
        let now = field.number(&base, 0);
        let new = other(field, now);
        let value = match field.kind {
            Kind::Bool => SetValue::Bool(new != 0.0),
            Kind::Number(_) => SetValue::Number(new),
        };
        let mut w = base.clone();
        w.events.push(EventConfig {
            at: EventTime {
                trial: 0,
                step: Some(3),
            },
            set: BTreeMap::from([(item.clone(), value)]),
        });
        let mut world = World::seeded(&w, 1).unwrap();
        world.start_trial(0);
        let mut seen = Vec::new();
        for step in 0..6 {
            world.sense(Stamp {
                step,
                ..Stamp::default()
            });
            seen.push(world.in_use(field, 0));
            world.apply(0).unwrap();
        }
        assert_eq!(seen[0], seen[2], "{item}: nothing changes before step 3");
        assert_ne!(
            seen[2], seen[3],
            "{item}: set at step 3, the world uses it from there"
        );
        assert_eq!(seen[3], seen[5], "{item}: and keeps it");
        walked += 1;
    }
    assert!(walked >= 13, "walked {walked} settable fields");
}
