//! The simulated world of the box-pushing robot: a top-down rapier2d arena closed by static
//! walls, movable boxes, and a two-wheeled disc robot with eight distance sensors, a front
//! bump sensor and a stuck sensor (paper, section 2.1).
//!
//! [`World`] is the whole environment. A sensory cycle is [`World::sense`] (read the sensors
//! at the current state) followed by [`World::apply`] (run one step of `time.step_s` virtual
//! seconds, split into `time.substeps` physics steps, with one motor command).
//!
//! Control is velocity-based. At every substep the robot's velocity is set from the command:
//! a forward command sets the linear velocity to `forward_speed` along the current heading,
//! a turn command sets the angular velocity to `turn_deg / step_s` (a command with both does
//! both; without `forward` the linear velocity is zero, without a turn the angular velocity
//! is zero). After the last substep the robot's velocities are zeroed, so between steps the
//! robot is at rest; the boxes keep their momentum (damped by their ground friction). Within
//! a substep contacts act on the robot like on any body of its mass: walls stop it, a box
//! pinned against a wall stops it, a pushed box slows it a little (~2 % for the paper's
//! 0.1 kg box) and an off-centre box or a wall met at an angle can turn it slightly (see
//! `scene.rs` for why the robot does not dominate the boxes).
//!
//! A world may change during a run (`[[event]]`, `[[regime]]`, see `timeline.rs`): the world
//! counts the steps of each trial itself and applies what holds at the start of each cycle;
//! [`World::start_trial`] builds each trial's scene with what holds at its start.
//!
//! Everything is deterministic: the same config, seed and command sequence give bit-identical
//! poses and metrics, in one world or across worlds and resets. No clock, no hash-order
//! dependence; the only random draws (regime switches, bit flips) come from streams seeded by
//! (seed, stream name, trial), and a world that uses neither takes none.
//!
//! Files: `scene.rs` builds the rapier sets from the config, `sensors.rs` holds the
//! distance, bump and stuck sensors, `ground.rs` the boxes' Coulomb ground friction,
//! `metrics.rs` the trial metrics, `timeline.rs` the
//! changes over a run, `regime.rs` the regime process, `error.rs` the error type and the
//! config checks.

mod error;
mod ground;
mod metrics;
mod regime;
mod scene;
mod sensors;
mod timeline;

pub use error::WorldError;
pub use metrics::{RegimeSpan, TrialMetrics};
pub use regime::{RegimeSwitches, RegimeTrace};
pub use timeline::SENSOR_NOISE;

use lida_core::config::WorldConfig;
use lida_core::{BitLayout, BitSet, Pose2, SensorFrame, Stamp, Stamped};
use rapier2d::prelude::Vector;

use metrics::MetricsTracker;
use scene::Scene;
use sensors::{SensorArray, StuckDetector};
use timeline::Timeline;

/// A motor command as the physics applies it.
#[derive(Clone, Copy, Debug)]
struct Motion {
    /// Linear speed along the heading (m/s) during the step.
    speed: f32,
    /// Angular velocity (rad/s) during the step.
    angvel: f32,
}

/// The whole environment: physics, robot, sensors and trial metrics.
pub struct World {
    /// The file's world.
    config: WorldConfig,
    /// The values in force now (`config` with the events and regimes that hold).
    current: WorldConfig,
    timeline: Timeline,
    layout: BitLayout,
    motions: Vec<Motion>,
    scene: Scene,
    sensors: SensorArray,
    stuck: StuckDetector,
    metrics: MetricsTracker,
}

fn box_centres<'a>(scene: &'a Scene) -> impl Iterator<Item = Vector> + 'a {
    scene
        .boxes
        .iter()
        .map(|&b| scene.physics.bodies[b].translation())
}

/// The motor commands of `config` as the physics applies them.
fn motions(config: &WorldConfig) -> Vec<Motion> {
    let robot = &config.robot;
    let step_s = config.time.step_s;
    robot
        .commands
        .iter()
        .map(|c| Motion {
            speed: if c.forward {
                robot.forward_speed as f32
            } else {
                0.0
            },
            // A gain of 1 leaves the angle as it is, bit for bit.
            angvel: ((robot.turn_gain * c.turn_deg).to_radians() / step_s) as f32,
        })
        .collect()
}

impl World {
    /// Builds the world in its initial configuration, in a run seeded 0 (see
    /// [`World::seeded`]).
    ///
    /// `config` is normally validated already; anything the simulation cannot run with (more
    /// than [`lida_core::bits::MAX_SENSORS`] sensors, zero substeps, a non-positive size or
    /// mass, a non-finite number, an event that sets an unknown path, ...) is still an error
    /// rather than a panic.
    pub fn new(config: &WorldConfig) -> Result<World, WorldError> {
        World::seeded(config, 0)
    }

    /// Builds the world for a run seeded `seed` (the seed of its regime switches and bit
    /// flips), at the start of trial 0.
    pub fn seeded(config: &WorldConfig, seed: u64) -> Result<World, WorldError> {
        error::validate(config)?;
        let mut timeline = Timeline::new(config, seed)?;
        let current = timeline.start_trial(config, 0);
        let names: Vec<&str> = config
            .robot
            .sensors
            .iter()
            .map(|s| s.name.as_str())
            .collect();
        let scene = Scene::build(&current);
        let mut world = World {
            layout: BitLayout::from_sensor_names(&names),
            motions: motions(&current),
            sensors: SensorArray::new(&current.robot),
            stuck: StuckDetector::new(&config.robot),
            metrics: MetricsTracker::new(Vec::new(), Vec::new()),
            scene,
            current,
            timeline,
            config: config.clone(),
        };
        world.restart_metrics();
        Ok(world)
    }

    /// The config this world was built from (the file's: [`World::in_force`] has the values
    /// its events and regimes make of it now).
    pub fn config(&self) -> &WorldConfig {
        &self.config
    }

    /// Names of the sensor bits: `<sensor>.near`, `<sensor>.far` in sensor order, then `bump`
    /// and `stuck`.
    pub fn layout(&self) -> &BitLayout {
        &self.layout
    }

    /// Names of the motor commands; [`World::apply`] takes an index into this list.
    pub fn command_names(&self) -> Vec<&str> {
        self.config
            .robot
            .commands
            .iter()
            .map(|c| c.name.as_str())
            .collect()
    }

    /// Names of the boxes, in the order of [`World::box_poses`] and the per-box metrics.
    pub fn box_names(&self) -> Vec<&str> {
        self.config.boxes.iter().map(|b| b.name.as_str()).collect()
    }

    /// Back to the exact initial configuration: [`World::start_trial`] of trial 0.
    pub fn reset(&mut self) {
        self.start_trial(0);
    }

    /// Trial `trial` starts: the physics is rebuilt from the config with the events that hold
    /// at the trial's start (regimes off), the stuck history and the trial metrics are
    /// cleared, the trial's random streams restart.
    pub fn start_trial(&mut self, trial: u32) {
        self.current = self.timeline.start_trial(&self.config, trial);
        self.scene = Scene::build(&self.current);
        self.motions = motions(&self.current);
        self.sensors = SensorArray::new(&self.current.robot);
        self.stuck.clear();
        self.restart_metrics();
    }

    /// The values in force now: the config with the events and regimes that hold.
    pub fn in_force(&self) -> &WorldConfig {
        &self.current
    }

    /// What the running world uses now for `field` (a row of the world schema) of item
    /// `index`: the physics' value of a body or collider property, a number that changes with
    /// the motions or sensors built from the config, or the value in force. For checking that a
    /// change mid-run reaches the simulation.
    pub fn in_use(&self, field: &lida_core::config::schema::Field, index: usize) -> f64 {
        use lida_core::config::schema::Live;
        if let Some(value) = self.scene.in_use(field.live, index) {
            return value;
        }
        match field.live {
            Live::Motions => {
                let weighted = self.motions.iter().enumerate().map(|(i, m)| {
                    (i as f64 + 1.0) * (7.0 * f64::from(m.speed) + f64::from(m.angvel))
                });
                weighted.sum()
            }
            Live::Sensors => self.sensors.fingerprint(),
            _ => field.number(&self.current, index),
        }
    }

    /// The regime in force now (`None`: the world has no `[[regime]]`).
    pub fn regime(&self) -> Option<String> {
        self.timeline.regime()
    }

    fn restart_metrics(&mut self) {
        let names = self.config.boxes.iter().map(|b| b.name.clone()).collect();
        self.metrics = MetricsTracker::new(names, box_centres(&self.scene).collect());
        if let Some(regime) = self.timeline.regime() {
            self.metrics.regime(0, regime);
        }
        for words in self.timeline.events_at(0) {
            self.metrics.event(words);
        }
    }

    /// Applies what changes at the start of the current step (once per step).
    fn begin_step(&mut self) {
        let step = self.metrics.steps();
        let Some(next) = self.timeline.begin_step(&self.config, step) else {
            return;
        };
        self.scene.retune(&self.current, &next);
        self.motions = motions(&next);
        self.sensors = SensorArray::new(&next.robot);
        self.current = next;
        if let Some(regime) = self.timeline.regime() {
            self.metrics.regime(step, regime);
        }
        for words in self.timeline.events_at(step) {
            self.metrics.event(words);
        }
    }

    /// Reads every sensor at the current state and records the pose in the stuck history.
    /// Does not step the physics (it first applies what changes at this step, if anything).
    /// The frame is stamped with `stamp`, the cycle it opens.
    pub fn sense(&mut self, stamp: Stamp) -> Stamped<SensorFrame> {
        self.begin_step();
        let mut ranges = Vec::with_capacity(self.sensors.len());
        self.sensors.ranges(&self.scene, &mut ranges);
        let mut bits = BitSet::EMPTY;
        for (i, range) in ranges.iter().enumerate() {
            let (near, far) = self.sensors.zones(*range);
            bits.set(self.layout.near(i), near);
            bits.set(self.layout.far(i), far);
        }
        bits.set(self.layout.bump(), self.sensors.bump(&self.scene));
        let robot = self.robot_pose();
        bits.set(self.layout.stuck(), self.stuck.push(robot));
        let flip = self.current.robot.sensing.flip_probability;
        self.timeline.flip(&mut bits, self.layout.len(), flip);
        let frame = SensorFrame {
            bits,
            ranges,
            robot,
            boxes: self.box_poses(),
        };
        Stamped::new(stamp, frame)
    }

    /// Runs one step (`time.substeps` physics steps) with motor command `command` and adds it
    /// to the trial metrics.
    pub fn apply(&mut self, command: usize) -> Result<(), WorldError> {
        self.apply_observed(Some(command), |_, _| {})
    }

    /// Runs one step with the robot's motors off (no command reached the world this step);
    /// boxes still coast and the metrics still count the step.
    pub fn idle(&mut self) {
        self.begin_step();
        let off = Motion {
            speed: 0.0,
            angvel: 0.0,
        };
        self.run_step_observed(off, &mut |_, _| {});
    }

    /// Like [`World::apply`] (or [`World::idle`] for `None`), calling `on_substep(substep,
    /// world)` after every physics substep: the source of the high-rate raw frames.
    pub fn apply_observed(
        &mut self,
        command: Option<usize>,
        mut on_substep: impl FnMut(u32, &World),
    ) -> Result<(), WorldError> {
        // What changes at this step applies before its physics (and before the command is
        // looked up: an event may change what a command does).
        self.begin_step();
        let motion = match command {
            None => Motion {
                speed: 0.0,
                angvel: 0.0,
            },
            Some(c) => *self.motions.get(c).ok_or(WorldError::CommandOutOfRange {
                index: c,
                count: self.motions.len(),
            })?,
        };
        self.run_step_observed(motion, &mut on_substep);
        Ok(())
    }

    fn run_step_observed(&mut self, motion: Motion, on_substep: &mut dyn FnMut(u32, &World)) {
        self.metrics.begin_step(box_centres(&self.scene));
        let robot = self.scene.robot;
        for substep in 0..self.config.time.substeps {
            let body = &mut self.scene.physics.bodies[robot];
            let heading = *body.rotation();
            body.set_linvel(heading * Vector::X * motion.speed, true);
            body.set_angvel(motion.angvel, true);
            self.scene.step();
            on_substep(substep, self);
        }
        let body = &mut self.scene.physics.bodies[robot];
        body.set_linvel(Vector::ZERO, true);
        body.set_angvel(0.0, true);
        self.metrics.end_step(box_centres(&self.scene));
    }

    /// The robot's pose now.
    pub fn robot_pose(&self) -> Pose2 {
        self.scene.pose(self.scene.robot)
    }

    /// The boxes' poses now, in config order.
    pub fn box_poses(&self) -> Vec<Pose2> {
        self.scene
            .boxes
            .iter()
            .map(|&b| self.scene.pose(b))
            .collect()
    }

    /// The trial metrics since the last reset.
    pub fn metrics(&self) -> TrialMetrics {
        self.metrics.snapshot(box_centres(&self.scene))
    }

    /// Teleports the robot to `pose` at rest (for tests and tools). Not counted in the
    /// distance metric; does not touch the stuck history.
    pub fn set_robot_pose(&mut self, pose: Pose2) {
        let robot = self.scene.robot;
        self.scene.teleport(robot, &pose);
    }

    /// Teleports box `index` (config order) to `pose` at rest; out-of-range indices are
    /// ignored. Not counted in the distance metric, but the displacement is measured from the
    /// reset pose.
    pub fn set_box_pose(&mut self, index: usize, pose: Pose2) {
        if let Some(&handle) = self.scene.boxes.get(index) {
            self.scene.teleport(handle, &pose);
        }
    }

    /// Duration of one step (`time.step_s`) in whole nanoseconds of virtual time.
    pub fn step_duration_ns(&self) -> u64 {
        (self.config.time.step_s * 1e9).round() as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PAPER_ARENA: &str = include_str!("../../../world_configs/paper_arena.toml");

    fn paper() -> WorldConfig {
        toml::from_str(PAPER_ARENA).expect("paper_arena.toml parses as a WorldConfig")
    }

    #[test]
    fn paper_arena_parses_and_builds() {
        let config = paper();
        let world = World::new(&config).expect("paper arena builds");
        assert_eq!(
            world.command_names(),
            ["forward", "left_13", "left_22", "right_13", "right_22"]
        );
        assert_eq!(world.layout().sensors(), 8);
        assert_eq!(world.layout().len(), 18);
        assert_eq!(world.layout().names()[0], "front_r2.near");
        assert_eq!(world.layout().names()[15], "right_rear.far");
        assert_eq!(world.box_poses().len(), 3);
        assert_eq!(world.step_duration_ns(), 50_000_000);
        let robot = world.robot_pose();
        assert!((robot.x - 0.5).abs() < 1e-6 && (robot.y - 0.3).abs() < 1e-6);
        assert!((robot.heading - std::f64::consts::FRAC_PI_2).abs() < 1e-6);
    }

    #[test]
    fn paper_robot_driving_forward_finds_and_pushes_the_middle_box() {
        let mut world = World::new(&paper()).unwrap();
        let layout = world.layout().clone();
        let front_near = ["front_r1.near", "front_l1.near"].map(|n| layout.index_of(n).unwrap());
        let first = world.sense(Stamp::default()).body;
        // box_middle starts 0.105 m ahead of the rim: in the front NEAR zone.
        assert!(
            front_near.iter().all(|&b| first.bits.get(b)),
            "{:?}",
            layout.describe(first.bits)
        );
        assert!(!first.bits.get(layout.bump()));
        // The gap of 0.105 m closes after about 21 steps of 5 mm.
        let mut bump_at = None;
        for step in 0..150 {
            world.apply(0).unwrap();
            let frame = world.sense(Stamp::default()).body;
            if bump_at.is_none() && frame.bits.get(layout.bump()) {
                bump_at = Some(step);
            }
        }
        let bump_at = bump_at.expect("box touched");
        assert!((19..=23).contains(&bump_at), "{bump_at}");
        // Pushed from y = 0.5 up against the top wall (y = 1): its centre stops at 0.95.
        let middle = world.box_poses()[1];
        assert!((middle.y - 0.95).abs() < 0.002, "{middle:?}");
        let m = world.metrics();
        assert!((m.per_box_distance_m[1] - 0.45).abs() < 0.005, "{m:?}");
        assert_eq!(m.per_box_distance_m[0], 0.0);
        assert_eq!(m.per_box_distance_m[2], 0.0);
    }
}
