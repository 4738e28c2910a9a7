//! Coulomb friction between the boxes and the ground (`box.ground_friction`).
//!
//! The top-down world has no ground body: rapier only sees the boxes' damping, which is
//! viscous (a force proportional to velocity) and so cannot hold a box still. A robot whose
//! drive re-imposes its speed at every substep hands even a 1000 kg box a little velocity at
//! every contact, and the box creeps. Coulomb friction has a static part, which is what keeps a
//! heavy box in place.
//!
//! The model, applied after each physics substep to every box with `ground_friction` μ > 0:
//! - Translation: the ground takes up to μ·g·dt of speed (g = 9.81 m/s²), against the velocity.
//!   If that stops the box (|v| ≤ μ·g·dt) it was held all substep long: its pose goes back to
//!   where the substep found it, at rest. Otherwise the velocity loses μ·g·dt and the position
//!   the step integrated moves back by that much times dt (semi-implicit Euler, with friction in
//!   the velocity stage).
//! - Rotation: the same, with the angular deceleration of a uniformly pressed rectangle,
//!   μ·g·r̄ / k², where r̄ is the mean distance of its area from the centre and k² = (w² + h²)/12
//!   its squared radius of gyration. Translation and rotation are treated apart (the coupling
//!   of a sliding and spinning box is left out).
//!
//! A box with μ = 0 is not touched, so worlds without ground friction step bit for bit as
//! before.

use rapier2d::prelude::*;

/// Standard gravity in m/s², pressing the boxes on the ground.
const GRAVITY: f64 = 9.81;

/// What the ground can take from one box in one substep.
#[derive(Clone, Copy, Debug)]
struct Hold {
    /// Speed the ground can take in one substep, m/s.
    linear: f32,
    /// Angular speed the ground can take in one substep, rad/s.
    angular: f32,
}

/// The ground under every box: `None` for a box without ground friction.
#[derive(Clone, Debug, Default)]
pub(crate) struct Ground {
    holds: Vec<Option<Hold>>,
    /// Each box's friction coefficient μ.
    friction: Vec<f64>,
    /// The boxes' poses before the substep, for the boxes with a hold.
    before: Vec<Pose>,
}

/// Mean distance from the centre of the points of a `w` × `h` rectangle.
fn mean_radius(w: f64, h: f64) -> f64 {
    let d = w.hypot(h);
    (d + w * w / (2.0 * h) * ((h + d) / w).ln() + h * h / (2.0 * w) * ((w + d) / h).ln()) / 6.0
}

impl Ground {
    /// The ground for the boxes of `config`, with substeps of `dt` seconds.
    pub fn new(config: &lida_core::config::WorldConfig, dt: f32) -> Ground {
        let holds = config
            .boxes
            .iter()
            .map(|b| {
                (b.ground_friction > 0.0).then(|| {
                    let decel = b.ground_friction * GRAVITY;
                    let gyration = (b.width * b.width + b.height * b.height) / 12.0;
                    Hold {
                        linear: (decel * f64::from(dt)) as f32,
                        angular: (decel * mean_radius(b.width, b.height) / gyration * f64::from(dt))
                            as f32,
                    }
                })
            })
            .collect();
        Ground {
            holds,
            friction: config.boxes.iter().map(|b| b.ground_friction).collect(),
            before: Vec::new(),
        }
    }

    /// The ground's friction coefficient under box `index` (0 if there is no such box).
    pub fn friction(&self, index: usize) -> f64 {
        self.friction.get(index).copied().unwrap_or(0.0)
    }

    /// Whether any box has ground friction (if not, [`Ground::step`] is a plain step).
    fn any(&self) -> bool {
        self.holds.iter().any(Option::is_some)
    }

    /// One physics substep of `physics`, with the ground's friction on `boxes` (config order).
    pub fn step(&mut self, physics: &mut PhysicsWorld, boxes: &[RigidBodyHandle], dt: f32) {
        if !self.any() {
            physics.step();
            return;
        }
        self.before.clear();
        self.before
            .extend(boxes.iter().map(|&b| *physics.bodies[b].position()));
        physics.step();
        for (i, hold) in self.holds.iter().enumerate() {
            if let Some(hold) = hold {
                apply(&mut physics.bodies[boxes[i]], self.before[i], *hold, dt);
            }
        }
    }
}

/// The ground's friction on one box after a substep that started at pose `before`.
fn apply(body: &mut RigidBody, before: Pose, hold: Hold, dt: f32) {
    let mut pose = *body.position();
    let v = body.linvel();
    let speed = v.length();
    if speed <= hold.linear {
        pose.translation = before.translation;
        body.set_linvel(Vector::ZERO, true);
    } else {
        let lost = v * (hold.linear / speed);
        pose.translation -= lost * dt;
        body.set_linvel(v - lost, true);
    }
    let w = body.angvel();
    if w.abs() <= hold.angular {
        pose.rotation = before.rotation;
        body.set_angvel(0.0, true);
    } else {
        let lost = hold.angular.copysign(w);
        pose.rotation = Rotation::new(pose.rotation.angle() - lost * dt);
        body.set_angvel(w - lost, true);
    }
    body.set_position(pose, true);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_mean_radius_of_a_square_is_the_known_constant() {
        // (√2 + ln(1 + √2)) / 6 of the side.
        let known = (2f64.sqrt() + (1.0 + 2f64.sqrt()).ln()) / 6.0;
        assert!((mean_radius(1.0, 1.0) - known).abs() < 1e-12);
        assert!((mean_radius(0.3, 0.1) - mean_radius(0.1, 0.3)).abs() < 1e-12);
    }
}
