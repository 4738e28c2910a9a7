//! Building the rapier2d world from a [`WorldConfig`]: walls, boxes and the robot.
//!
//! The scene is rebuilt from scratch (same insertion order, fresh pipeline and caches) on every
//! reset, so every trial starts from a bit-identical physics state.
//!
//! Physics choices that the config does not spell out:
//! - Top-down world: gravity is zero; ground friction is the boxes' linear and angular damping,
//!   plus, for boxes that set `ground_friction`, a Coulomb friction applied after each substep
//!   (`ground.rs`).
//! - `IntegrationParameters::length_unit` is [`LENGTH_UNIT`] (0.1 m) because the bodies are
//!   centimetre-sized: rapier's slop, prediction distance and contact-recycling distance are
//!   scaled to it. Contact recycling is off so contacts are recomputed every substep.
//! - The broad phase's incremental BVH optimizer is off (see `empty_physics`), so scene queries
//!   are valid after every step, including the zero-length refresh after a teleport.
//! - Nothing sleeps: a handful of bodies costs nothing awake, and never sleeping keeps
//!   teleports and wake-ups out of the picture.
//! - The robot is in the same dominance group as the boxes ([`ROBOT_DOMINANCE`]): it is a
//!   finite mass whose velocity is re-imposed at every substep (a strong velocity-controlled
//!   drive). A higher group would make the boxes weightless to it, and a box caught between
//!   the robot and a wall is then squeezed into the wall while the robot drives through it
//!   (measured: the paper robot ends with its rim at the wall and the box half inside it; a
//!   freely pushed box also sinks ~6 mm into the robot). In the same group the chain
//!   robot-box-wall stops the robot (≤ 1 mm overlap), which is what makes it stuck; the price
//!   is that an off-centre box turns the robot slightly while pushed (~1° over 40 steps).

use crate::ground::Ground;
use lida_core::config::schema::{FIELDS, Live};
use lida_core::config::{PoseConfig, WorldConfig};
use rapier2d::prelude::*;

/// Length scale handed to rapier (metres): the size of the robot and the boxes.
pub(crate) const LENGTH_UNIT: f32 = 0.1;

/// Dominance group of the robot; boxes are in group 0. Kept at 0 on purpose (module docs).
pub(crate) const ROBOT_DOMINANCE: i8 = 0;

/// The rapier state of one trial and the handles of the bodies the environment drives and reads.
pub(crate) struct Scene {
    /// All of rapier's sets and pipelines.
    pub physics: PhysicsWorld,
    /// The robot's body.
    pub robot: RigidBodyHandle,
    /// The boxes' bodies, in config order.
    pub boxes: Vec<RigidBodyHandle>,
    /// The boxes' colliders, in config order.
    pub box_colliders: Vec<ColliderHandle>,
    /// The static walls' colliders: the four boundary walls, then the config's.
    pub walls: Vec<ColliderHandle>,
    /// Physics time step (one substep) in seconds.
    pub dt: f32,
    /// The boxes' Coulomb friction with the ground (`ground.rs`).
    ground: Ground,
}

fn pose_of(pose: &PoseConfig) -> Pose {
    Pose::new(
        Vector::new(pose.x as f32, pose.y as f32),
        pose.heading_deg.to_radians() as f32,
    )
}

impl Scene {
    /// Builds the scene of `config` (already validated) in its initial configuration, with
    /// broad and narrow phase up to date so that it can be sensed before the first step.
    pub fn build(config: &WorldConfig) -> Scene {
        let dt = (config.time.step_s / f64::from(config.time.substeps)) as f32;
        let mut physics = empty_physics(dt);
        let walls = insert_walls(&mut physics, config);

        let (boxes, box_colliders) = config
            .boxes
            .iter()
            .map(|b| {
                let body = RigidBodyBuilder::dynamic()
                    .pose(pose_of(&b.pose))
                    .linear_damping(b.linear_damping as f32)
                    .angular_damping(b.angular_damping as f32)
                    .can_sleep(false);
                let collider = ColliderBuilder::cuboid(b.width as f32 / 2.0, b.height as f32 / 2.0)
                    .mass(b.mass as f32)
                    .friction(b.friction as f32);
                physics.insert(body, collider)
            })
            .unzip();

        let r = &config.robot;
        let robot_body = RigidBodyBuilder::dynamic()
            .pose(pose_of(&r.pose))
            .dominance_group(ROBOT_DOMINANCE)
            .can_sleep(false);
        let robot_collider = ColliderBuilder::ball(r.radius as f32)
            .mass(r.mass as f32)
            .friction(r.friction as f32);
        let (robot, _) = physics.insert(robot_body, robot_collider);

        let mut scene = Scene {
            physics,
            robot,
            boxes,
            box_colliders,
            walls,
            dt,
            ground: Ground::new(config, dt),
        };
        scene.refresh();
        scene
    }

    /// Carries the changes from `old` to `new` (the same world but for the values an event
    /// or a regime sets) into the bodies and colliders, by the world schema's [`Live`] hook of
    /// each settable field that differs. Rapier takes a new mass into the body's mass
    /// properties at the next step. The robot's motions and sensors are rebuilt by the world
    /// (`World::begin_step`); the sensing noise is read at every step.
    pub fn retune(&mut self, old: &WorldConfig, new: &WorldConfig) {
        let mut ground = false;
        for field in FIELDS.iter().filter(|f| f.settable()) {
            for i in 0..field.items(new) {
                let value = field.number(new, i);
                if field.number(old, i) == value {
                    continue;
                }
                let v = value as f32;
                let colliders = &mut self.physics.colliders;
                let bodies = &mut self.physics.bodies;
                match field.live {
                    Live::BoxMass => colliders[self.box_colliders[i]].set_mass(v),
                    Live::BoxFriction => colliders[self.box_colliders[i]].set_friction(v),
                    Live::BoxLinearDamping => bodies[self.boxes[i]].set_linear_damping(v),
                    Live::BoxAngularDamping => bodies[self.boxes[i]].set_angular_damping(v),
                    Live::GroundFriction => ground = true,
                    Live::WallFriction => {
                        for &wall in &self.walls {
                            colliders[wall].set_friction(v);
                        }
                    }
                    Live::Motions | Live::Sensors | Live::PerStep | Live::Fixed => {}
                }
            }
        }
        if ground {
            self.ground = Ground::new(new, self.dt);
        }
    }

    /// What the simulation holds now for a field with hook `live`, of item `index`: the
    /// collider's mass or friction, the body's damping, the ground's friction, the walls'
    /// friction (`None` for hooks the scene does not hold).
    pub fn in_use(&self, live: Live, index: usize) -> Option<f64> {
        let colliders = &self.physics.colliders;
        let bodies = &self.physics.bodies;
        let value = match live {
            Live::BoxMass => colliders[self.box_colliders[index]].mass(),
            Live::BoxFriction => colliders[self.box_colliders[index]].friction(),
            Live::BoxLinearDamping => bodies[self.boxes[index]].linear_damping(),
            Live::BoxAngularDamping => bodies[self.boxes[index]].angular_damping(),
            Live::GroundFriction => return Some(self.ground.friction(index)),
            Live::WallFriction => colliders[*self.walls.first()?].friction(),
            Live::Motions | Live::Sensors | Live::PerStep | Live::Fixed => return None,
        };
        Some(f64::from(value))
    }

    /// One physics substep, with the ground's friction on the boxes.
    pub fn step(&mut self) {
        self.ground.step(&mut self.physics, &self.boxes, self.dt);
    }

    /// Brings broad phase, narrow phase and collider poses up to date with user changes
    /// (insertions, teleports) without letting time pass: a zero-length physics step.
    pub fn refresh(&mut self) {
        self.physics.integration_parameters.dt = 0.0;
        self.physics.step();
        self.physics.integration_parameters.dt = self.dt;
    }

    /// Teleports `body` to `pose` at rest and refreshes the collision state.
    pub fn teleport(&mut self, body: RigidBodyHandle, pose: &lida_core::Pose2) {
        let rb = &mut self.physics.bodies[body];
        rb.set_position(
            Pose::new(
                Vector::new(pose.x as f32, pose.y as f32),
                pose.heading as f32,
            ),
            true,
        );
        rb.set_linvel(Vector::ZERO, true);
        rb.set_angvel(0.0, true);
        self.refresh();
    }

    /// Pose of `body` in lida's terms.
    pub fn pose(&self, body: RigidBodyHandle) -> lida_core::Pose2 {
        let p = self.physics.bodies[body].position();
        lida_core::Pose2 {
            x: f64::from(p.translation.x),
            y: f64::from(p.translation.y),
            heading: f64::from(p.rotation.angle()),
        }
    }
}

/// A rapier world with nothing in it yet and the physics choices of the module docs: no
/// gravity, no deferred BVH optimization, [`LENGTH_UNIT`], no contact recycling.
fn empty_physics(dt: f32) -> PhysicsWorld {
    let mut physics = PhysicsWorld {
        gravity: Vector::ZERO,
        // The default optimizer may move the BVH out of the broad phase for a deferred
        // pass that a zero-length step (see `refresh`) never joins, leaving scene queries
        // blind until the next real step. With a dozen colliders tree quality is moot.
        broad_phase: BroadPhaseBvh::with_optimization_strategy(BvhOptimizationStrategy::None),
        ..PhysicsWorld::default()
    };
    physics.integration_parameters = IntegrationParameters {
        dt,
        length_unit: LENGTH_UNIT,
        contact_recycling: false,
        ..IntegrationParameters::default()
    };
    physics
}

/// Inserts the static colliders: the four boundary walls, then the config's walls in order.
fn insert_walls(physics: &mut PhysicsWorld, config: &WorldConfig) -> Vec<ColliderHandle> {
    // Boundary walls: four static cuboids just outside [0, width] x [0, height], long
    // enough to close the corners.
    let arena = &config.arena;
    let (w, h, t) = (
        arena.width as f32,
        arena.height as f32,
        arena.wall_thickness as f32,
    );
    let wall_friction = arena.wall_friction as f32;
    let boundary = [
        // (centre x, centre y, half x, half y)
        (w / 2.0, -t / 2.0, w / 2.0 + t, t / 2.0),
        (w / 2.0, h + t / 2.0, w / 2.0 + t, t / 2.0),
        (-t / 2.0, h / 2.0, t / 2.0, h / 2.0 + t),
        (w + t / 2.0, h / 2.0, t / 2.0, h / 2.0 + t),
    ];
    let mut handles = Vec::with_capacity(boundary.len() + config.walls.len());
    for (x, y, hx, hy) in boundary {
        handles.push(
            physics.insert_collider(
                ColliderBuilder::cuboid(hx, hy)
                    .translation(Vector::new(x, y))
                    .friction(wall_friction),
                None,
            ),
        );
    }
    for wall in &config.walls {
        handles.push(
            physics.insert_collider(
                ColliderBuilder::cuboid(wall.width as f32 / 2.0, wall.height as f32 / 2.0)
                    .translation(Vector::new(wall.x as f32, wall.y as f32))
                    .rotation(wall.rotation_deg.to_radians() as f32)
                    .friction(wall_friction),
                None,
            ),
        );
    }
    handles
}
