//! The robot's sensors: distance rays, the front bump sensor and the stuck sensor.
//!
//! - **Distance sensors.** Sensor `i` sits on the robot's rim at `mount_deg` from the heading
//!   and looks towards `facing_deg` from the heading. It casts `rays_per_sensor` rays spread
//!   evenly across its field of view (edges included; a single ray looks along the centre),
//!   each at most `range_m` long from the rim point (the sensor's own `range_m`, else
//!   `robot.sensing.range_m`), ignoring the robot itself. Its range is the shortest hit
//!   (`None`: nothing within reach). A ray starting inside a body reads 0. NEAR is
//!   `range < near_m`, FAR is `near_m <= range < far_m`. A disabled sensor casts no ray and
//!   reads `None`.
//! - **Bump.** A geometric query at the current poses, not the narrow phase's contact
//!   manifolds (which date from the start of the last substep): every collider overlapping a
//!   disc of `radius + contact_distance_m` around the robot is tested with parry's contact
//!   query (prediction `contact_distance_m`); the bump is on when the contact point on the
//!   robot's rim lies within `±half_arc_deg` of the heading.
//! - **Stuck.** A ring of the last `cycles` sensed poses; on when it is full and every pair of
//!   poses agrees within the position and heading tolerances.
//!
//! Nothing here allocates per call except the `ranges` vector a frame hands out.

use std::collections::VecDeque;

use lida_core::Pose2;
use lida_core::config::RobotConfig;
use rapier2d::parry::shape::Ball;
use rapier2d::prelude::*;

use crate::scene::Scene;

/// Precomputed geometry of the distance and bump sensors, in the robot's frame.
pub(crate) struct SensorArray {
    /// Rim point of each sensor, robot frame (x along the heading).
    mounts: Vec<Vector>,
    /// Unit ray directions, robot frame: sensor `i` owns `rays[i * per_sensor..][..per_sensor]`.
    rays: Vec<Vector>,
    per_sensor: usize,
    /// How far each sensor reaches (`None`: disabled).
    reach: Vec<Option<f32>>,
    near: f64,
    far: f64,
    /// The robot's disc, and the disc grown by the bump's contact distance.
    body: Ball,
    bump_reach: Ball,
    contact_distance: f32,
    /// `cos(half_arc)`: a rim point is in the front arc when its unit direction's x is at least this.
    bump_cos: f32,
}

impl SensorArray {
    /// Each sensor's reach, weighted by its place (a disabled one counts −1): a number that
    /// changes when any sensor's reach or enabled flag does.
    pub(crate) fn fingerprint(&self) -> f64 {
        let reach = self.reach.iter().map(|r| r.map_or(-1.0, f64::from));
        reach.enumerate().map(|(i, r)| (i as f64 + 1.0) * r).sum()
    }
}

fn unit(angle_rad: f64) -> Vector {
    Vector::new(angle_rad.cos() as f32, angle_rad.sin() as f32)
}

impl SensorArray {
    /// The sensors of `robot` (already validated).
    pub fn new(robot: &RobotConfig) -> Self {
        let per_sensor = robot.sensing.rays_per_sensor as usize;
        let fov = robot.sensing.fov_deg.to_radians();
        let radius = robot.radius as f32;
        let mut mounts = Vec::with_capacity(robot.sensors.len());
        let mut rays = Vec::with_capacity(robot.sensors.len() * per_sensor);
        for sensor in &robot.sensors {
            mounts.push(unit(sensor.mount_deg.to_radians()) * radius);
            let facing = sensor.facing_deg.to_radians();
            for k in 0..per_sensor {
                let offset = if per_sensor == 1 {
                    0.0
                } else {
                    -fov / 2.0 + fov * k as f64 / (per_sensor - 1) as f64
                };
                rays.push(unit(facing + offset));
            }
        }
        let contact_distance = robot.bump.contact_distance_m as f32;
        let half_arc = robot
            .bump
            .half_arc_deg
            .to_radians()
            .min(std::f64::consts::PI);
        let reach = robot
            .sensors
            .iter()
            .map(|s| {
                s.enabled
                    .then(|| s.range_m.unwrap_or(robot.sensing.range_m) as f32)
            })
            .collect();
        SensorArray {
            mounts,
            rays,
            per_sensor,
            reach,
            near: robot.sensing.near_m,
            far: robot.sensing.far_m,
            body: Ball::new(radius),
            bump_reach: Ball::new(radius + contact_distance),
            contact_distance,
            bump_cos: half_arc.cos() as f32,
        }
    }

    /// Number of distance sensors.
    pub fn len(&self) -> usize {
        self.mounts.len()
    }

    /// Range of every distance sensor at the scene's current state, appended to `out`.
    pub fn ranges(&self, scene: &Scene, out: &mut Vec<Option<f64>>) {
        let physics = &scene.physics;
        let pose = *physics.bodies[scene.robot].position();
        let query = physics
            .query_pipeline_with_filter(QueryFilter::default().exclude_rigid_body(scene.robot));
        for (i, (mount, reach)) in self.mounts.iter().zip(&self.reach).enumerate() {
            let Some(reach) = *reach else {
                out.push(None);
                continue;
            };
            let origin = pose.transform_point(*mount);
            let mut best: Option<f32> = None;
            for dir in &self.rays[i * self.per_sensor..][..self.per_sensor] {
                let ray = Ray::new(origin, pose.rotation * *dir);
                if let Some((_, toi)) = query.cast_ray(&ray, reach, true) {
                    best = Some(best.map_or(toi, |b| b.min(toi)));
                }
            }
            out.push(best.map(f64::from));
        }
    }

    /// The NEAR/FAR bits of one range: `(near, far)`.
    pub fn zones(&self, range: Option<f64>) -> (bool, bool) {
        match range {
            Some(r) if r < self.near => (true, false),
            Some(r) if r < self.far => (false, true),
            _ => (false, false),
        }
    }

    /// Whether any other collider touches the robot's front arc.
    pub fn bump(&self, scene: &Scene) -> bool {
        let physics = &scene.physics;
        let pose = *physics.bodies[scene.robot].position();
        let query = physics
            .query_pipeline_with_filter(QueryFilter::default().exclude_rigid_body(scene.robot));
        let dispatcher = query.dispatcher;
        query
            .intersect_shape(pose, &self.bump_reach)
            .any(|(_, collider)| {
                let pos12 = pose.inv_mul(collider.position());
                match dispatcher.contact(
                    &pos12,
                    &self.body,
                    collider.shape(),
                    self.contact_distance,
                ) {
                    // `point1` is on the robot's rim in the robot's frame (x: heading).
                    Ok(Some(contact)) => {
                        let dir = contact.point1.normalize_or_zero();
                        dir != Vector::ZERO && dir.x >= self.bump_cos
                    }
                    _ => false,
                }
            })
    }
}

/// The stuck sensor: the last `cycles` sensed poses.
pub(crate) struct StuckDetector {
    history: VecDeque<Pose2>,
    cycles: usize,
    position_tolerance: f64,
    heading_tolerance: f64,
}

/// `a - b` wrapped into `[-pi, pi]`.
fn angle_difference(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(std::f64::consts::TAU);
    if d > std::f64::consts::PI {
        d - std::f64::consts::TAU
    } else {
        d
    }
}

impl StuckDetector {
    /// A detector with an empty history.
    pub fn new(robot: &RobotConfig) -> Self {
        let cycles = robot.stuck.cycles as usize;
        StuckDetector {
            history: VecDeque::with_capacity(cycles + 1),
            cycles,
            position_tolerance: robot.stuck.position_tolerance_m,
            heading_tolerance: robot.stuck.heading_tolerance_deg.to_radians(),
        }
    }

    /// Forgets every pose.
    pub fn clear(&mut self) {
        self.history.clear();
    }

    /// Records this cycle's pose and says whether the robot is stuck.
    pub fn push(&mut self, pose: Pose2) -> bool {
        if self.history.len() == self.cycles {
            self.history.pop_front();
        }
        self.history.push_back(pose);
        self.history.len() == self.cycles
            && self.history.iter().enumerate().all(|(i, a)| {
                self.history.iter().skip(i + 1).all(|b| {
                    (a.x - b.x).hypot(a.y - b.y) <= self.position_tolerance
                        && angle_difference(a.heading, b.heading).abs() <= self.heading_tolerance
                })
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angle_difference_wraps() {
        let d = angle_difference(3.1, -3.1);
        assert!((d - (6.2 - std::f64::consts::TAU)).abs() < 1e-12, "{d}");
        assert!((angle_difference(0.5, 0.2) - 0.3).abs() < 1e-12);
    }
}
