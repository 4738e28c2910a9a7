//! Verification recomputes a recording exactly, and names the first divergence when a
//! recorded motor command was changed.

use lida_record::{Recorder, RunInfo, verify};
use lida_runtime::{Protocol, run_in_process};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn record(path: &Path) {
    let (agent, world) = lida_config::load_pair(
        root().join("agent_configs/dynamic.toml"),
        root().join("world_configs/paper_arena.toml"),
    )
    .unwrap();
    let protocol = Protocol {
        seed: 2,
        trials: 2,
        steps: 40,
        ..Protocol::default()
    };
    let info = RunInfo {
        run_id: protocol.run_id.to_string(),
        seed: 2,
        agent_config: toml::to_string(&agent.config).unwrap(),
        world_config: toml::to_string(&world.config).unwrap(),
        ..RunInfo::default()
    };
    let mut recorder = Recorder::create(path, &info).unwrap();
    run_in_process(&agent.config, &world.config, &protocol, &mut recorder).unwrap();
    let written = recorder.finish().unwrap();
    let counts: std::collections::BTreeMap<String, u64> = lida_record::inspect(path)
        .unwrap()
        .channels
        .into_iter()
        .map(|c| (c.topic, c.messages))
        .collect();
    let drawn: u64 = counts
        .iter()
        .filter(|(t, _)| t.starts_with("/lida/fsm/") || t.as_str() == "/lida/policy")
        .map(|(_, n)| n)
        .sum();
    // 9 ports, plus the Foxglove scene and transform, per cycle; 5 substep frames per applied
    // step; the two trial ends, on the environment's port and Foxglove's; the FSMs' rewards
    // and policies.
    assert_eq!(written, 2 * 41 * 11 + 2 * 40 * 5 + 2 * 2 + drawn);
}

/// Copies `from` to `to`, with the SMS output of cycle `nth` passed through `edit`.
fn rewrite(from: &Path, to: &Path, nth: usize, edit: impl Fn(&mut serde_json::Value)) {
    let bytes = std::fs::read(from).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let mut writer =
        mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(to).unwrap())).unwrap();
    for index in &summary.metadata_indexes {
        writer
            .write_metadata(&mcap::read::metadata(&bytes, index).unwrap())
            .unwrap();
    }
    let mut channels: BTreeMap<u16, u16> = BTreeMap::new();
    let mut seen = 0;
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let id = *channels.entry(m.channel.id).or_insert_with(|| {
            let schema = m.channel.schema.as_ref().unwrap();
            let sid = writer
                .add_schema(&schema.name, &schema.encoding, &schema.data)
                .unwrap();
            writer
                .add_channel(
                    sid,
                    &m.channel.topic,
                    &m.channel.message_encoding,
                    &BTreeMap::new(),
                )
                .unwrap()
        });
        let mut data = m.data.to_vec();
        if m.channel.topic.ends_with("/sms/output") {
            if seen == nth {
                let mut v: serde_json::Value = serde_json::from_slice(&data).unwrap();
                edit(&mut v);
                data = serde_json::to_vec(&v).unwrap();
            }
            seen += 1;
        }
        let header = mcap::records::MessageHeader {
            channel_id: id,
            sequence: m.sequence,
            log_time: m.log_time,
            publish_time: m.publish_time,
        };
        writer.write_to_known_channel(&header, &data).unwrap();
    }
    writer.finish().unwrap();
}

#[test]
fn a_recording_verifies_and_a_changed_command_is_the_first_divergence() {
    let dir = tempfile::tempdir().unwrap();
    let (good, bad) = (dir.path().join("good.mcap"), dir.path().join("bad.mcap"));
    record(&good);
    let v = verify(&good).unwrap();
    assert_eq!((v.cycles, v.divergence), (82, None));
    // Cycle 50 = trial 1, step 9: change its command.
    rewrite(&good, &bad, 50, |v| {
        let c = v["body"]["command"]["command"].as_u64().unwrap();
        v["body"]["command"]["command"] = serde_json::json!((c + 1) % 5);
    });
    let v = verify(&bad).unwrap();
    let d = v.divergence.expect("the changed command is found");
    assert_eq!(
        (v.cycles, d.trial, d.step, d.field.as_str()),
        (50, 1, 9, "command.command")
    );
    assert_ne!(d.recorded, d.recomputed);
}

#[test]
fn the_scene_draws_walls_boxes_robot_and_one_segment_per_sensor_ray() {
    use foxglove::{Decode, Encode};
    let world = lida_config::load_world(root().join("world_configs/paper_arena.toml"))
        .unwrap()
        .config;
    let mut w = lida_environment::World::new(&world).unwrap();
    let frame = w.sense(lida_core::Stamp {
        virtual_ns: 1_500_000_000,
        ..Default::default()
    });
    let scene = lida_record::foxglove::scene(&world, &frame);
    // Through the SDK's encoding and back, as Foxglove reads it.
    let mut bytes = Vec::new();
    scene.encode(&mut bytes).unwrap();
    let scene = foxglove::messages::SceneUpdate::decode(bytes.as_slice()).unwrap();
    let entities = &scene.entities;
    let ids: Vec<&str> = entities.iter().map(|e| e.id.as_str()).collect();
    assert_eq!(ids, ["walls", "boxes", "robot"]);
    assert_eq!(entities[0].cubes.len(), 4 + world.walls.len());
    assert_eq!(entities[1].cubes.len(), world.boxes.len());
    // Rays are LINE_LISTs: two points per sensor, green ones in range.
    let lines = &entities[2].lines;
    let list = foxglove::messages::line_primitive::Type::LineList as i32;
    assert!(lines.iter().all(|l| l.r#type == list));
    let points: usize = lines.iter().map(|l| l.points.len()).sum();
    assert_eq!(points, 2 * world.robot.sensors.len());
    let in_range = frame.body.ranges.iter().filter(|r| r.is_some()).count();
    let green = lines
        .iter()
        .find(|l| l.color.is_some_and(|c| c.g == 0.8))
        .map_or(0, |l| l.points.len() / 2);
    assert_eq!(green, in_range);
    let t = entities[2].timestamp.unwrap();
    assert_eq!((t.sec(), t.nsec()), (1, 500_000_000));
    let box0 = entities[1].cubes[0].pose.unwrap().position.unwrap();
    assert!((box0.x - world.boxes[0].pose.x).abs() < 1e-6);
}

#[test]
fn the_scene_writer_draws_exactly_the_scene() {
    let world = lida_config::load_world(root().join("world_configs/paper_arena.toml"))
        .unwrap()
        .config;
    let writer = lida_record::foxglove::SceneWriter::new(world.clone());
    let mut w = lida_environment::World::new(&world).unwrap();
    for step in 0..30u32 {
        let frame = w.sense(lida_core::Stamp {
            step,
            virtual_ns: u64::from(step) * 1_700_000_123,
            ..Default::default()
        });
        assert_eq!(
            writer.scene(frame.stamp.virtual_ns, &frame.body),
            lida_record::foxglove::scene(&world, &frame)
        );
        w.apply(step as usize % 3).unwrap();
    }
}
