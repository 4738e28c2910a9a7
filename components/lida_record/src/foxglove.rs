//! Foxglove's well-known messages, built with Foxglove's own SDK (`foxglove::messages`), so
//! that a recording and the live viewer open in Foxglove with the arena drawn:
//! `foxglove.SceneUpdate` (walls and boxes as cubes, the robot as a cylinder, its sensor rays
//! as lines) and `foxglove.FrameTransform` (the robot's frame in the arena's). They travel in
//! the SDK's encoding (protobuf) with the SDK's schemas (`Encode::get_schema`).

use foxglove::messages::{
    Color, CubePrimitive, CylinderPrimitive, Duration, FrameTransform, LinePrimitive, Point3, Pose,
    Quaternion, SceneEntity, SceneUpdate, Timestamp, Vector3, line_primitive,
};
use lida_core::config::WorldConfig;
use lida_core::{Pose2, SensorFrame, Stamped};

/// The arena's frame.
pub const ARENA_FRAME: &str = "arena";
/// The robot's frame.
pub const ROBOT_FRAME: &str = "robot";

/// A virtual time as Foxglove's timestamp (saturating past year 2106 of virtual time).
fn time(ns: u64) -> Timestamp {
    let sec = u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX);
    Timestamp::new(sec, (ns % 1_000_000_000) as u32)
}

fn yaw(heading: f64) -> Quaternion {
    Quaternion {
        x: 0.0,
        y: 0.0,
        z: (heading / 2.0).sin(),
        w: (heading / 2.0).cos(),
    }
}

fn vector(x: f64, y: f64, z: f64) -> Vector3 {
    Vector3 { x, y, z }
}

fn pose(x: f64, y: f64, z: f64, heading: f64) -> Option<Pose> {
    Some(Pose {
        position: Some(vector(x, y, z)),
        orientation: Some(yaw(heading)),
    })
}

fn rgba(r: f64, g: f64, b: f64, a: f64) -> Option<Color> {
    Some(Color { r, g, b, a })
}

/// An empty list of ray segments (LINE_LIST: each pair of points is one ray).
fn rays(color: Option<Color>) -> LinePrimitive {
    LinePrimitive {
        r#type: line_primitive::Type::LineList as i32,
        pose: pose(0.0, 0.0, 0.06, 0.0),
        thickness: 0.003,
        scale_invariant: false,
        points: Vec::new(),
        color,
        colors: Vec::new(),
        indices: Vec::new(),
    }
}

fn entity(id: &str, frame: &str, t: Timestamp) -> SceneEntity {
    SceneEntity {
        timestamp: Some(t),
        frame_id: frame.to_owned(),
        id: id.to_owned(),
        // Zero: until replaced.
        lifetime: Some(Duration::new(0, 0)),
        frame_locked: frame != ARENA_FRAME,
        ..SceneEntity::default()
    }
}

/// The scene of one sensory frame: walls, boxes, the robot and its sensor rays (green where
/// something is in range, grey otherwise).
pub fn scene(world: &WorldConfig, frame: &Stamped<SensorFrame>) -> SceneUpdate {
    let t = time(frame.stamp.virtual_ns);
    let frame = &frame.body;
    SceneUpdate {
        deletions: Vec::new(),
        entities: vec![
            walls(world, t),
            boxes(world, frame, t),
            robot(world, frame, t),
        ],
    }
}

/// Draws [`scene`] for frame after frame, cheaply: the walls never move, so their entity is
/// built once and each frame only restamps it.
pub struct SceneWriter {
    world: WorldConfig,
    walls: SceneEntity,
}

impl SceneWriter {
    /// Builds the walls of `world` once.
    pub fn new(world: WorldConfig) -> Self {
        let walls = walls(&world, Timestamp::new(0, 0));
        Self { world, walls }
    }

    /// The scene of `frame` at virtual time `virtual_ns` (equal to [`scene`]'s).
    pub fn scene(&self, virtual_ns: u64, frame: &SensorFrame) -> SceneUpdate {
        let t = time(virtual_ns);
        let mut walls = self.walls.clone();
        walls.timestamp = Some(t);
        SceneUpdate {
            deletions: Vec::new(),
            entities: vec![
                walls,
                boxes(&self.world, frame, t),
                robot(&self.world, frame, t),
            ],
        }
    }
}

/// The arena's walls and the world's inner walls.
fn walls(world: &WorldConfig, t: Timestamp) -> SceneEntity {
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
            size: Some(vector(sx, sy, 0.1)),
            color: grey,
        });
    }
    for wall in &world.walls {
        walls.cubes.push(CubePrimitive {
            pose: pose(wall.x, wall.y, 0.05, wall.rotation_deg.to_radians()),
            size: Some(vector(wall.width, wall.height, 0.1)),
            color: grey,
        });
    }
    walls
}

/// The boxes where the frame saw them.
fn boxes(world: &WorldConfig, frame: &SensorFrame, t: Timestamp) -> SceneEntity {
    let mut boxes = entity("boxes", ARENA_FRAME, t);
    for (b, p) in world.boxes.iter().zip(&frame.boxes) {
        boxes.cubes.push(CubePrimitive {
            pose: pose(p.x, p.y, 0.05, p.heading),
            size: Some(vector(b.width, b.height, 0.1)),
            color: rgba(0.85, 0.55, 0.2, 1.0),
        });
    }
    boxes
}

/// The robot and its sensor rays, in the robot's frame.
fn robot(world: &WorldConfig, frame: &SensorFrame, t: Timestamp) -> SceneEntity {
    let r = &world.robot;
    let mut robot = entity("robot", ROBOT_FRAME, t);
    robot.cylinders.push(CylinderPrimitive {
        pose: pose(0.0, 0.0, 0.04, 0.0),
        size: Some(vector(2.0 * r.radius, 2.0 * r.radius, 0.08)),
        bottom_scale: 1.0,
        top_scale: 1.0,
        color: rgba(0.2, 0.4, 0.9, 1.0),
    });
    // Two line lists (rays with something in range, rays without) rather than a line per
    // ray: the scene of a frame stays small.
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
        list.points.push(Point3 {
            x: sx,
            y: sy,
            z: 0.0,
        });
        list.points.push(Point3 {
            x: sx + length * facing.cos(),
            y: sy + length * facing.sin(),
            z: 0.0,
        });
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
        timestamp: Some(time(virtual_ns)),
        parent_frame_id: ARENA_FRAME.to_owned(),
        child_frame_id: ROBOT_FRAME.to_owned(),
        translation: Some(vector(robot.x, robot.y, 0.0)),
        rotation: Some(yaw(robot.heading)),
    }
}
