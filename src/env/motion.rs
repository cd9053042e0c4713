//! Robot motion through rapier's kinematic character controller.

use rapier3d::control::{CharacterLength, KinematicCharacterController};
use rapier3d::prelude::*;
use serde::{Deserialize, Serialize};

use crate::physics::{FLOOR_COLLIDER_ID, PhysicsScene, RobotPose, wrap_angle};

use super::action::{Action, DiscreteAction};

/// What happens when a motion would penetrate an obstacle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum CollisionMode {
    /// Stop at the contact (default, as Habitat without sliding).
    #[default]
    Block,
    /// Slide along the obstacle (rapier's character controller sliding).
    Slide,
}

/// Motion parameters. Defaults in brackets.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MotionConfig {
    /// Distance of a forward step, metres [0.25].
    pub forward_m: f32,
    /// Angle of a turn, degrees [30].
    pub turn_deg: f32,
    /// Largest |linear velocity|, m/s [0.3: Stretch].
    pub max_linear_mps: f32,
    /// Largest |angular velocity|, rad/s [1.9: Stretch].
    pub max_angular_radps: f32,
    /// Duration of one continuous step, seconds [1.0].
    pub dt_secs: f32,
    /// Block or slide at obstacles [block].
    pub collision: CollisionMode,
    /// Gap kept between the robot and obstacles, metres [0.005].
    pub skin_m: f32,
}

impl Default for MotionConfig {
    fn default() -> Self {
        Self {
            forward_m: 0.25,
            turn_deg: 30.0,
            max_linear_mps: 0.3,
            max_angular_radps: 1.9,
            dt_secs: 1.0,
            collision: CollisionMode::Block,
            skin_m: 0.005,
        }
    }
}

impl MotionConfig {
    /// Checks every field; on error returns `(field, value, expected)`.
    pub fn validate(&self) -> Result<(), (&'static str, String, &'static str)> {
        for (field, v) in [
            ("motion.forward_m", self.forward_m),
            ("motion.turn_deg", self.turn_deg),
            ("motion.max_linear_mps", self.max_linear_mps),
            ("motion.max_angular_radps", self.max_angular_radps),
            ("motion.dt_secs", self.dt_secs),
            ("motion.skin_m", self.skin_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err((field, v.to_string(), "a finite positive number"));
            }
        }
        Ok(())
    }
}

/// The result of one motion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotionOutcome {
    /// The new pose.
    pub pose: RobotPose,
    /// Contacts reported by the controller during the motion (every hit counts).
    pub contacts: u32,
    /// Distance actually travelled, metres.
    pub travelled_m: f32,
    /// Simulated duration, seconds: `dt_secs` for velocity actions; for discrete and waypoint
    /// actions the time at the velocity limits (`|turn| / max_angular_radps + travelled /
    /// max_linear_mps`).
    pub duration_s: f32,
}

/// Moves the robot from `pose` by `action`: turns are in place (blocked if the turned
/// footprint would intersect an obstacle), translations go through
/// [`KinematicCharacterController::move_shape`] with the robot's collider, the floor excluded.
pub fn apply_motion(
    physics: &PhysicsScene,
    config: &MotionConfig,
    pose: RobotPose,
    action: &Action,
) -> MotionOutcome {
    if let Action::Waypoint {
        x_m,
        y_m,
        stop: false,
    } = *action
    {
        return drive_to(physics, config, pose, x_m, y_m);
    }
    let (distance, turn) = match *action {
        Action::Discrete(DiscreteAction::Stop)
        | Action::Velocity { stop: true, .. }
        | Action::Waypoint { .. } => (0.0, 0.0),
        Action::Discrete(DiscreteAction::MoveForward) => (config.forward_m, 0.0),
        Action::Discrete(DiscreteAction::TurnLeft) => (0.0, config.turn_deg.to_radians()),
        Action::Discrete(DiscreteAction::TurnRight) => (0.0, -config.turn_deg.to_radians()),
        Action::Velocity {
            linear_mps,
            angular_radps,
            ..
        } => (linear_mps * config.dt_secs, angular_radps * config.dt_secs),
    };
    let mut contacts = 0;
    let mut current = pose;
    // Unicycle: half the turn, the translation, the other half.
    let half = 0.5 * turn;
    if half != 0.0 {
        let (p, c) = rotate(physics, current, half);
        current = p;
        contacts += c;
    }
    let mut travelled_m = 0.0;
    if distance != 0.0 {
        let (p, c, d) = translate(physics, config, current, distance);
        current = p;
        contacts += c;
        travelled_m = d;
    }
    if half != 0.0 {
        let (p, c) = rotate(physics, current, turn - half);
        current = p;
        contacts += c;
    }
    let duration_s = match *action {
        Action::Velocity { stop: false, .. } => config.dt_secs,
        _ => {
            let turned = wrap_angle(current.yaw - pose.yaw).abs();
            turned / config.max_angular_radps + travelled_m / config.max_linear_mps
        }
    };
    MotionOutcome {
        pose: current,
        contacts,
        travelled_m,
        duration_s,
    }
}

/// Waypoint motion: turn in place towards `(x, y)` in steps of at most `turn_deg` (stopping at
/// the first blocked step), then drive straight to it, stopping at the first contact (block
/// mode, whatever `collision` says).
fn drive_to(
    physics: &PhysicsScene,
    config: &MotionConfig,
    pose: RobotPose,
    x: f32,
    y: f32,
) -> MotionOutcome {
    let (dx, dy) = (x - pose.x, y - pose.y);
    let distance = (dx * dx + dy * dy).sqrt();
    let mut current = pose;
    let mut contacts = 0;
    let mut turned = 0.0f32;
    // Closer than the controller's skin: only a turn would be left, and its heading is noise.
    if distance > config.skin_m {
        let turn = wrap_angle(dy.atan2(dx) - pose.yaw);
        let max_step = config.turn_deg.to_radians();
        let steps = (turn.abs() / max_step).ceil().max(1.0);
        let step = turn / steps;
        for _ in 0..steps as usize {
            let (p, c) = rotate(physics, current, step);
            if c > 0 {
                contacts += c;
                break;
            }
            current = p;
            turned += step.abs();
        }
    }
    let mut travelled_m = 0.0;
    if contacts == 0 && distance > config.skin_m {
        let block = MotionConfig {
            collision: CollisionMode::Block,
            ..*config
        };
        let (p, c, d) = translate(physics, &block, current, distance);
        current = p;
        contacts += c;
        travelled_m = d;
    }
    MotionOutcome {
        pose: current,
        contacts,
        travelled_m,
        duration_s: turned / config.max_angular_radps + travelled_m / config.max_linear_mps,
    }
}

fn rotate(physics: &PhysicsScene, pose: RobotPose, angle: f32) -> (RobotPose, u32) {
    let turned = RobotPose::new(pose.x, pose.y, wrap_angle(pose.yaw + angle));
    let before = physics.contacts_at(pose).map(|c| c.len()).unwrap_or(0);
    match physics.contacts_at(turned) {
        // Turning may not create new penetrations.
        Ok(c) if c.len() <= before => (turned, 0),
        _ => (pose, 1),
    }
}

/// The character controller of `config`: flat floor, no steps, slopes or snapping; sliding
/// along obstacles only in [`CollisionMode::Slide`].
fn controller(config: &MotionConfig) -> KinematicCharacterController {
    KinematicCharacterController {
        up: Vector::Z,
        offset: CharacterLength::Absolute(config.skin_m),
        slide: config.collision == CollisionMode::Slide,
        autostep: None,
        snap_to_ground: None,
        max_slope_climb_angle: 0.0,
        min_slope_slide_angle: std::f32::consts::FRAC_PI_2,
        ..KinematicCharacterController::default()
    }
}

fn translate(
    physics: &PhysicsScene,
    config: &MotionConfig,
    pose: RobotPose,
    distance: f32,
) -> (RobotPose, u32, f32) {
    let controller = controller(config);
    let world = physics.world();
    let not_floor = |_h: ColliderHandle, c: &Collider| c.user_data != u128::from(FLOOR_COLLIDER_ID);
    let filter = QueryFilter::default().predicate(&not_floor);
    let queries = world.query_pipeline_with_filter(filter);
    let desired = Vector::new(distance * pose.yaw.cos(), distance * pose.yaw.sin(), 0.0);
    let start = pose.to_pose(physics.floor_z());
    let mut contacts = 0u32;
    let shape = physics.robot_shape();
    let t = match block_translation(&controller, &queries, shape.as_ref(), &start, desired) {
        Some((t, hit)) => {
            contacts += u32::from(hit);
            t
        }
        None => {
            controller
                .move_shape(1.0, &queries, shape.as_ref(), &start, desired, |_| {
                    contacts += 1
                })
                .translation
        }
    };
    let next = RobotPose::new(pose.x + t.x, pose.y + t.y, pose.yaw);
    (next, contacts, (t.x * t.x + t.y * t.y).sqrt())
}

/// What [`KinematicCharacterController::move_shape`] computes for a blocking controller (no
/// slide, steps or snapping, static scene) moving by `desired`: one shape cast towards it,
/// stopping at the first obstacle (`(translation, whether it hit)`), the same operations in
/// the same order, so the same bits. Without the controller's ground detection (contact
/// manifolds with every nearby collider, twice, whose result only friction against kinematic
/// bodies and snapping would use) it is about half the cost of a step's motion. `None` where
/// `move_shape` takes another path: a sliding controller, or a move too short to cast.
fn block_translation(
    controller: &KinematicCharacterController,
    queries: &QueryPipeline,
    shape: &dyn Shape,
    start: &Pose,
    desired: Vector,
) -> Option<(Vector, bool)> {
    let CharacterLength::Absolute(offset) = controller.offset else {
        return None;
    };
    if controller.slide || controller.autostep.is_some() || controller.snap_to_ground.is_some() {
        return None;
    }
    let (dir, dist) = rapier3d::utils::try_normalize_and_get_length(desired, 1.0e-5)?;
    let at = Pose::from_translation(Vector::ZERO) * *start;
    let cast = rapier3d::parry::query::ShapeCastOptions {
        target_distance: offset,
        stop_at_penetration: false,
        max_time_of_impact: dist,
        compute_impact_geometry_on_penetration: true,
    };
    Some(match queries.cast_shape(&at, dir, shape, cast) {
        Some((_, hit)) => (Vector::ZERO + dir * hit.time_of_impact, true),
        None => (Vector::ZERO + desired, false),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::RobotConfig;
    use rand::{Rng, SeedableRng};

    #[test]
    fn block_translation_is_move_shape_bit_for_bit() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("assets/apartment/apartment_1.scene_dataset_config.json");
        let scene = crate::scene::load_scene(&path, None).unwrap();
        let physics = PhysicsScene::new(&scene, RobotConfig::default()).unwrap();
        let controller = controller(&MotionConfig::default());
        assert!(!controller.slide, "the default motion blocks");
        let world = physics.world();
        let not_floor =
            |_h: ColliderHandle, c: &Collider| c.user_data != u128::from(FLOOR_COLLIDER_ID);
        let queries =
            world.query_pipeline_with_filter(QueryFilter::default().predicate(&not_floor));
        let shape = physics.robot_shape();
        let (lo, hi) = physics.bounds();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let (mut hits, mut free) = (0, 0);
        for _ in 0..400 {
            let pose = RobotPose::new(
                rng.random_range(lo.x..hi.x),
                rng.random_range(lo.y..hi.y),
                rng.random_range(-3.1..3.1),
            );
            let distance = rng.random_range(0.02f32..1.5);
            let desired = Vector::new(distance * pose.yaw.cos(), distance * pose.yaw.sin(), 0.0);
            let start = pose.to_pose(physics.floor_z());
            let mut events = 0u32;
            let want = controller
                .move_shape(1.0, &queries, shape.as_ref(), &start, desired, |_| {
                    events += 1
                })
                .translation;
            let (got, hit) =
                block_translation(&controller, &queries, shape.as_ref(), &start, desired).unwrap();
            assert_eq!(
                got.to_array().map(f32::to_bits),
                want.to_array().map(f32::to_bits)
            );
            assert_eq!(u32::from(hit), events);
            (hits, free) = (hits + usize::from(hit), free + usize::from(!hit));
        }
        assert!(
            hits > 50 && free > 50,
            "both cases exercised: {hits} hits, {free} free"
        );
        let sliding = KinematicCharacterController {
            slide: true,
            ..controller
        };
        let start = RobotPose::new(0.0, 0.0, 0.0).to_pose(physics.floor_z());
        assert!(block_translation(&sliding, &queries, shape.as_ref(), &start, Vector::X).is_none());
        assert!(
            block_translation(&controller, &queries, shape.as_ref(), &start, Vector::ZERO)
                .is_none()
        );
    }
}
