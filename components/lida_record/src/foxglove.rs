//! Foxglove's well-known messages, so that a recording opens in Foxglove with the arena
//! drawn: `foxglove.SceneUpdate` (walls and boxes as cubes, the robot as a cylinder, its
//! sensor rays as lines) and `foxglove.FrameTransform` (the robot's frame in the arena's).
//! Field names and required fields follow Foxglove's published JSON schemas; the schemas
//! stored in a recording are generated from these types.

use lida_core::config::WorldConfig;
use lida_core::{Pose2, SensorFrame};
use schemars::JsonSchema;
use serde::Serialize;

/// foxglove `time`.
#[derive(Clone, Copy, Debug, Serialize, JsonSchema)]
pub struct Time {
    /// Seconds.
    pub sec: u64,
    /// Nanoseconds.
    pub nsec: u32,
}

impl Time {
    fn from_ns(ns: u64) -> Self {
        Self {
            sec: ns / 1_000_000_000,
            nsec: (ns % 1_000_000_000) as u32,
        }
    }
}

/// foxglove.Vector3
#[derive(Clone, Copy, Debug, Serialize, JsonSchema)]
pub struct Vector3 {
    /// x
    pub x: f64,
    /// y
    pub y: f64,
    /// z
    pub z: f64,
}

/// foxglove.Quaternion
#[derive(Clone, Copy, Debug, Serialize, JsonSchema)]
pub struct Quaternion {
    /// x
    pub x: f64,
    /// y
    pub y: f64,
    /// z
    pub z: f64,
    /// w
    pub w: f64,
}

/// foxglove.Pose
#[derive(Clone, Copy, Debug, Serialize, JsonSchema)]
pub struct Pose {
    /// Position.
    pub position: Vector3,
    /// Orientation.
    pub orientation: Quaternion,
}

/// foxglove.Color
#[derive(Clone, Copy, Debug, Serialize, JsonSchema)]
pub struct Color {
    /// Red, 0..1.
    pub r: f64,
    /// Green, 0..1.
    pub g: f64,
    /// Blue, 0..1.
    pub b: f64,
    /// Alpha, 0..1.
    pub a: f64,
}

/// foxglove.CubePrimitive
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct CubePrimitive {
    /// Centre and orientation.
    pub pose: Pose,
    /// Size along each axis.
    pub size: Vector3,
    /// Colour.
    pub color: Color,
}

/// foxglove.CylinderPrimitive
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct CylinderPrimitive {
    /// Centre and orientation.
    pub pose: Pose,
    /// Bounding box size.
    pub size: Vector3,
    /// Bottom radius scale.
    pub bottom_scale: f64,
    /// Top radius scale.
    pub top_scale: f64,
    /// Colour.
    pub color: Color,
}

/// foxglove.LinePrimitive
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct LinePrimitive {
    /// 0 LINE_STRIP, 1 LINE_LOOP, 2 LINE_LIST.
    #[serde(rename = "type")]
    pub kind: u8,
    /// Origin of the points.
    pub pose: Pose,
    /// Thickness.
    pub thickness: f64,
    /// Thickness in pixels rather than metres.
    pub scale_invariant: bool,
    /// Points.
    pub points: Vec<Vector3>,
    /// Colour of the whole line.
    pub color: Color,
    /// Per-point colours (empty: `color`).
    pub colors: Vec<Color>,
    /// Indices into `points` (empty: in order).
    pub indices: Vec<u32>,
}

/// foxglove.KeyValuePair
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct KeyValuePair {
    /// Key.
    pub key: String,
    /// Value.
    pub value: String,
}

/// foxglove.SceneEntity (the primitive kinds lida does not use stay empty).
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct SceneEntity {
    /// Timestamp.
    pub timestamp: Time,
    /// Frame of reference.
    pub frame_id: String,
    /// Identifier (replaces an earlier entity with the same id).
    pub id: String,
    /// Lifetime (zero: until replaced).
    pub lifetime: Time,
    /// Follow `frame_id` as it moves.
    pub frame_locked: bool,
    /// Metadata.
    pub metadata: Vec<KeyValuePair>,
    /// Arrows (unused).
    pub arrows: Vec<serde_json::Value>,
    /// Cubes.
    pub cubes: Vec<CubePrimitive>,
    /// Spheres (unused).
    pub spheres: Vec<serde_json::Value>,
    /// Cylinders.
    pub cylinders: Vec<CylinderPrimitive>,
    /// Lines.
    pub lines: Vec<LinePrimitive>,
    /// Triangles (unused).
    pub triangles: Vec<serde_json::Value>,
    /// Texts (unused).
    pub texts: Vec<serde_json::Value>,
    /// Models (unused).
    pub models: Vec<serde_json::Value>,
}

/// foxglove.SceneUpdate
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct SceneUpdate {
    /// Deletions (none).
    pub deletions: Vec<serde_json::Value>,
    /// Entities to add or replace.
    pub entities: Vec<SceneEntity>,
}

/// foxglove.FrameTransform
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct FrameTransform {
    /// Timestamp.
    pub timestamp: Time,
    /// Parent frame.
    pub parent_frame_id: String,
    /// Child frame.
    pub child_frame_id: String,
    /// Translation of the child in the parent.
    pub translation: Vector3,
    /// Rotation of the child in the parent.
    pub rotation: Quaternion,
}

/// The arena's frame.
pub const ARENA_FRAME: &str = "arena";
/// The robot's frame.
pub const ROBOT_FRAME: &str = "robot";

fn yaw(heading: f64) -> Quaternion {
    Quaternion {
        x: 0.0,
        y: 0.0,
        z: ((heading / 2.0).sin() * 1e6).round() / 1e6,
        w: ((heading / 2.0).cos() * 1e6).round() / 1e6,
    }
}

fn pose(x: f64, y: f64, z: f64, heading: f64) -> Pose {
    Pose {
        position: Vector3 {
            x: display(x),
            y: display(y),
            z,
        },
        orientation: yaw(heading),
    }
}

/// Display precision: 0.1 mm. The exact poses are in `environment/frame`; shorter numbers keep
/// the scene cheap to write.
fn display(v: f64) -> f64 {
    (v * 1e4).round() / 1e4
}

fn point(x: f64, y: f64) -> Vector3 {
    Vector3 {
        x: display(x),
        y: display(y),
        z: 0.0,
    }
}

/// An empty list of ray segments (LINE_LIST: each pair of points is one ray).
fn rays(color: Color) -> LinePrimitive {
    LinePrimitive {
        kind: 2,
        pose: pose(0.0, 0.0, 0.06, 0.0),
        thickness: 0.003,
        scale_invariant: false,
        points: Vec::new(),
        color,
        colors: Vec::new(),
        indices: Vec::new(),
    }
}

fn rgba(r: f64, g: f64, b: f64, a: f64) -> Color {
    Color { r, g, b, a }
}

fn entity(id: &str, frame: &str, t: Time) -> SceneEntity {
    SceneEntity {
        timestamp: t,
        frame_id: frame.to_owned(),
        id: id.to_owned(),
        lifetime: Time { sec: 0, nsec: 0 },
        frame_locked: frame != ARENA_FRAME,
        metadata: Vec::new(),
        arrows: Vec::new(),
        cubes: Vec::new(),
        spheres: Vec::new(),
        cylinders: Vec::new(),
        lines: Vec::new(),
        triangles: Vec::new(),
        texts: Vec::new(),
        models: Vec::new(),
    }
}

/// The scene of one sensory frame: walls, boxes, the robot and its sensor rays (green where
/// something is in range, grey otherwise).
pub fn scene(world: &WorldConfig, frame: &SensorFrame) -> SceneUpdate {
    let t = Time::from_ns(frame.stamp.virtual_ns);
    SceneUpdate {
        deletions: Vec::new(),
        entities: vec![
            walls(world, t),
            boxes(world, frame, t),
            robot(world, frame, t),
        ],
    }
}

/// Writes the JSON of [`scene`] for frame after frame, cheaply: the walls never move, so their
/// entity is serialised once and each frame writes only its timestamp in front of it. The
/// bytes are those of `serde_json::to_vec(&scene(world, frame))`.
pub struct SceneWriter {
    world: WorldConfig,
    /// The walls entity's JSON after its timestamp (`"frame_id":...}`), if it could be split.
    walls_after_timestamp: Option<Vec<u8>>,
}

impl SceneWriter {
    /// Serialises the walls of `world` once.
    pub fn new(world: WorldConfig) -> Self {
        const HEAD: &[u8] = br#"{"timestamp":{"sec":0,"nsec":0},"#;
        let walls_after_timestamp = serde_json::to_vec(&walls(&world, Time { sec: 0, nsec: 0 }))
            .ok()
            .and_then(|json| json.strip_prefix(HEAD).map(<[u8]>::to_vec));
        Self {
            world,
            walls_after_timestamp,
        }
    }

    /// The scene of `frame`, as JSON, into `out` (cleared first).
    pub fn write(&self, frame: &SensorFrame, out: &mut Vec<u8>) -> serde_json::Result<()> {
        out.clear();
        let Some(walls_tail) = &self.walls_after_timestamp else {
            return serde_json::to_writer(out, &scene(&self.world, frame));
        };
        let t = Time::from_ns(frame.stamp.virtual_ns);
        out.extend_from_slice(br#"{"deletions":[],"entities":[{"timestamp":"#);
        serde_json::to_writer(&mut *out, &t)?;
        out.push(b',');
        out.extend_from_slice(walls_tail);
        out.push(b',');
        serde_json::to_writer(&mut *out, &boxes(&self.world, frame, t))?;
        out.push(b',');
        serde_json::to_writer(&mut *out, &robot(&self.world, frame, t))?;
        out.extend_from_slice(b"]}");
        Ok(())
    }
}

/// The arena's walls and the world's inner walls.
fn walls(world: &WorldConfig, t: Time) -> SceneEntity {
    let a = &world.arena;
    let (w, h, th) = (a.width, a.height, a.wall_thickness);
    let mut walls = entity("walls", ARENA_FRAME, t);
    let grey = rgba(0.45, 0.45, 0.5, 1.0);
    for (x, y, sx, sy) in [
        (w / 2.0, -th / 2.0, w + 2.0 * th, th),
        (w / 2.0, h + th / 2.0, w + 2.0 * th, th),
        (-th / 2.0, h / 2.0, th, h),
        (w + th / 2.0, h / 2.0, th, h),
    ] {
        walls.cubes.push(CubePrimitive {
            pose: pose(x, y, 0.05, 0.0),
            size: Vector3 {
                x: sx,
                y: sy,
                z: 0.1,
            },
            color: grey,
        });
    }
    for wall in &world.walls {
        walls.cubes.push(CubePrimitive {
            pose: pose(wall.x, wall.y, 0.05, wall.rotation_deg.to_radians()),
            size: Vector3 {
                x: wall.width,
                y: wall.height,
                z: 0.1,
            },
            color: grey,
        });
    }
    walls
}

/// The boxes where the frame saw them.
fn boxes(world: &WorldConfig, frame: &SensorFrame, t: Time) -> SceneEntity {
    let mut boxes = entity("boxes", ARENA_FRAME, t);
    for (b, p) in world.boxes.iter().zip(&frame.boxes) {
        boxes.cubes.push(CubePrimitive {
            pose: pose(p.x, p.y, 0.05, p.heading),
            size: Vector3 {
                x: b.width,
                y: b.height,
                z: 0.1,
            },
            color: rgba(0.85, 0.55, 0.2, 1.0),
        });
    }
    boxes
}

/// The robot and its sensor rays, in the robot's frame.
fn robot(world: &WorldConfig, frame: &SensorFrame, t: Time) -> SceneEntity {
    let r = &world.robot;
    let mut robot = entity("robot", ROBOT_FRAME, t);
    robot.cylinders.push(CylinderPrimitive {
        pose: pose(0.0, 0.0, 0.04, 0.0),
        size: Vector3 {
            x: 2.0 * r.radius,
            y: 2.0 * r.radius,
            z: 0.08,
        },
        bottom_scale: 1.0,
        top_scale: 1.0,
        color: rgba(0.2, 0.4, 0.9, 1.0),
    });
    // Two line lists (rays with something in range, rays without) rather than a line per
    // ray: the scene of a frame stays a few hundred bytes of floats.
    let mut hit = rays(rgba(0.1, 0.8, 0.2, 1.0));
    let mut miss = rays(rgba(0.6, 0.6, 0.6, 0.5));
    for (sensor, range) in r.sensors.iter().zip(&frame.ranges) {
        let (mount, facing) = (
            sensor.mount_deg.to_radians(),
            sensor.facing_deg.to_radians(),
        );
        let (sx, sy) = (r.radius * mount.cos(), r.radius * mount.sin());
        let length = range.unwrap_or(r.sensing.range_m);
        let list = if range.is_some() { &mut hit } else { &mut miss };
        list.points.push(point(sx, sy));
        list.points.push(point(
            sx + length * facing.cos(),
            sy + length * facing.sin(),
        ));
    }
    robot.lines = [hit, miss]
        .into_iter()
        .filter(|l| !l.points.is_empty())
        .collect();
    robot
}

/// The robot's frame in the arena's.
pub fn robot_transform(virtual_ns: u64, robot: &Pose2) -> FrameTransform {
    FrameTransform {
        timestamp: Time::from_ns(virtual_ns),
        parent_frame_id: ARENA_FRAME.to_owned(),
        child_frame_id: ROBOT_FRAME.to_owned(),
        translation: Vector3 {
            x: display(robot.x),
            y: display(robot.y),
            z: 0.0,
        },
        rotation: yaw(robot.heading),
    }
}
