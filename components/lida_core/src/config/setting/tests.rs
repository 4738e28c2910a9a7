//! Paths resolve against the world's names, values are checked by type and range, and
//! wrong values say what was meant.

use super::*;
use crate::config::world::*;

fn world() -> WorldConfig {
    let pose = PoseConfig {
        x: 0.5,
        y: 0.5,
        heading_deg: 0.0,
    };
    let a_box = |name: &str| BoxConfig {
        name: name.into(),
        width: 0.1,
        height: 0.1,
        mass: 0.1,
        friction: 0.5,
        linear_damping: 5.0,
        angular_damping: 5.0,
        ground_friction: 0.0,
        pose,
    };
    WorldConfig {
        time: TimeConfig {
            step_s: 0.05,
            substeps: 5,
        },
        arena: ArenaConfig {
            width: 1.0,
            height: 1.0,
            wall_thickness: 0.05,
            wall_friction: 0.5,
        },
        walls: Vec::new(),
        boxes: vec![a_box("left"), a_box("right")],
        robot: RobotConfig {
            radius: 0.045,
            mass: 0.2,
            friction: 0.2,
            pose,
            forward_speed: 0.1,
            turn_gain: 1.0,
            commands: vec![CommandConfig {
                name: "left_13".into(),
                forward: false,
                turn_deg: 13.0,
            }],
            sensing: SensingConfig {
                fov_deg: 15.0,
                range_m: 0.3,
                near_m: 0.15,
                far_m: 0.25,
                rays_per_sensor: 3,
                flip_probability: 0.0,
            },
            sensors: vec![SensorConfig {
                name: "front".into(),
                mount_deg: 0.0,
                facing_deg: 0.0,
                enabled: true,
                range_m: None,
            }],
            bump: BumpConfig {
                half_arc_deg: 45.0,
                contact_distance_m: 0.002,
            },
            stuck: StuckConfig {
                position_tolerance_m: 0.0005,
                heading_tolerance_deg: 0.5,
                cycles: 2,
            },
        },
        events: Vec::new(),
        regimes: Vec::new(),
    }
}

fn set(w: &WorldConfig, path: &str, value: SetValue) -> Result<WorldConfig, InvalidConfig> {
    let setting = Setting::parse(w, "event[0].set", path, &value)?;
    let mut out = w.clone();
    setting.apply(&mut out);
    Ok(out)
}

#[test]
fn every_path_of_the_table_sets_its_field() {
    let w = world();
    let n = SetValue::Number;
    assert_eq!(
        set(&w, "box.*.mass", n(1000.0)).unwrap().boxes[1].mass,
        1000.0
    );
    let one = set(&w, "box.right.friction", n(0.0)).unwrap();
    assert_eq!((one.boxes[0].friction, one.boxes[1].friction), (0.5, 0.0));
    assert_eq!(
        set(&w, "box.left.linear_damping", n(1.0)).unwrap().boxes[0].linear_damping,
        1.0
    );
    assert_eq!(
        set(&w, "box.*.angular_damping", n(2.0)).unwrap().boxes[1].angular_damping,
        2.0
    );
    assert_eq!(
        set(&w, "arena.wall_friction", n(0.0))
            .unwrap()
            .arena
            .wall_friction,
        0.0
    );
    assert_eq!(
        set(&w, "robot.forward_speed", n(0.2))
            .unwrap()
            .robot
            .forward_speed,
        0.2
    );
    assert_eq!(
        set(&w, "robot.turn_gain", n(-1.0)).unwrap().robot.turn_gain,
        -1.0
    );
    let turned = set(&w, "robot.command.*.turn_deg", n(-20.0)).unwrap();
    assert_eq!(turned.robot.commands[0].turn_deg, -20.0);
    let forward = set(&w, "robot.command.left_13.forward", SetValue::Bool(true)).unwrap();
    assert!(forward.robot.commands[0].forward);
    let flips = set(&w, "robot.sensing.flip_probability", n(0.25)).unwrap();
    assert_eq!(flips.robot.sensing.flip_probability, 0.25);
    let off = set(&w, "robot.sensor.front.enabled", SetValue::Bool(false)).unwrap();
    assert!(!off.robot.sensors[0].enabled);
    let short = set(&w, "robot.sensor.*.range_m", n(0.1)).unwrap();
    assert_eq!(short.robot.sensors[0].range_m, Some(0.1));
    assert_eq!(
        set(&w, "box.left.ground_friction", n(0.3)).unwrap().boxes[0].ground_friction,
        0.3
    );
    assert_eq!(all_paths(&w).len(), 5 * 3 + 4 + 2 * 2 + 2 * 2);
}

#[test]
fn an_unknown_path_lists_the_paths_there_are() {
    let w = world();
    for path in [
        "box.*.mas",
        "box.middle.mass",
        "robot.forward_sped",
        "robot.sensor.*",
    ] {
        let e = set(&w, path, SetValue::Number(1.0)).unwrap_err();
        assert_eq!(e.path, "event[0].set");
        assert_eq!(e.message, format!("unknown world path `{path}`"));
        assert!(e.candidates.iter().any(|c| c == "box.*.mass"), "{e:?}");
        assert!(
            e.candidates
                .iter()
                .any(|c| c == "robot.sensor.front.range_m")
        );
    }
}

#[test]
fn a_wrong_type_suggests_the_value_meant() {
    let w = world();
    let e = set(&w, "box.*.mass", SetValue::Text("1000".into())).unwrap_err();
    assert!(e.message.contains("takes a finite number > 0"), "{e}");
    assert_eq!(e.suggestion.as_deref(), Some("\"box.*.mass\" = 1000"));
    let e = set(&w, "robot.sensor.*.enabled", SetValue::Number(0.0)).unwrap_err();
    assert_eq!(
        e.suggestion.as_deref(),
        Some("\"robot.sensor.*.enabled\" = false")
    );
    // Nothing to convert: the world's own value.
    let e = set(&w, "robot.turn_gain", SetValue::Bool(true)).unwrap_err();
    assert_eq!(e.suggestion.as_deref(), Some("\"robot.turn_gain\" = 1"));
    let e = set(&w, "robot", SetValue::Table).unwrap_err();
    assert!(e.message.starts_with("unknown world path"), "{e}");
}

#[test]
fn values_out_of_range_are_rejected() {
    let w = world();
    for (path, v) in [
        ("box.*.mass", 0.0),
        ("box.left.friction", -0.1),
        ("robot.sensing.flip_probability", 1.5),
        ("robot.command.*.turn_deg", 200.0),
        ("robot.turn_gain", f64::NAN),
        ("robot.sensor.front.range_m", 0.0),
    ] {
        let e = set(&w, path, SetValue::Number(v)).unwrap_err();
        assert!(e.message.starts_with(&format!("`{path}` takes")), "{e}");
    }
}

#[test]
fn named_entries_override_wildcards_whatever_the_key_order() {
    let mut w = world();
    // `#` sorts before `*`: in key order the named entry would come first.
    w.boxes[0].name = "#a".into();
    let mut table = SetTable::new();
    table.insert("box.#a.mass".into(), SetValue::Number(2.0));
    table.insert("box.*.mass".into(), SetValue::Number(1.0));
    assert_eq!(table.keys().next().map(String::as_str), Some("box.#a.mass"));
    let settings = parse_set(&w, "regime[0].set", &table).unwrap();
    let mut out = w.clone();
    settings.iter().for_each(|s| s.apply(&mut out));
    assert_eq!((out.boxes[0].mass, out.boxes[1].mass), (2.0, 1.0));
    let e = parse_set(&w, "regime[0].set", &SetTable::new()).unwrap_err();
    assert_eq!(e.path, "regime[0].set");
}
