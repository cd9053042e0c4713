//! The rapier world of a scene, and collision queries for the robot.

use rapier3d::prelude::*;

use crate::math::Vec3;
use crate::scene::Scene;

use super::error::PhysicsError;
use super::robot::{RobotConfig, RobotPose};

/// `user_data` of the floor collider (scene objects carry their instance id).
pub const FLOOR_COLLIDER_ID: u32 = 0;

/// A contact between the robot and the scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    /// Instance id of the object touched ([`FLOOR_COLLIDER_ID`] for the floor plane).
    pub instance_id: u32,
}

/// The first collision along a path of waypoints.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathCollision {
    /// Index of the segment (`waypoints[i] -> waypoints[i + 1]`) where the robot first touches
    /// an obstacle.
    pub segment: usize,
    /// Distance travelled along the path before the contact, metres.
    pub distance_m: f32,
    /// The robot pose at the contact.
    pub pose: RobotPose,
    /// The object hit.
    pub instance_id: u32,
}

/// A rapier world holding every scene object as a fixed trimesh collider (its instance id in
/// `user_data`), a floor plane, and the robot's collider shape for queries.
pub struct PhysicsScene {
    world: PhysicsWorld,
    robot: RobotConfig,
    robot_shape: SharedShape,
    floor_z: f32,
    bounds: (Vec3, Vec3),
}

impl std::fmt::Debug for PhysicsScene {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PhysicsScene")
            .field("colliders", &self.world.colliders.len())
            .field("robot", &self.robot)
            .field("floor_z", &self.floor_z)
            .finish()
    }
}

impl PhysicsScene {
    /// Builds the world: one fixed trimesh collider per object, plus a floor plane under the
    /// scene's floor height.
    ///
    /// # Errors
    /// [`PhysicsError::Robot`] for an invalid robot config, [`PhysicsError::Collider`] when an
    /// object's mesh cannot become a collider.
    pub fn new(scene: &Scene, robot: RobotConfig) -> Result<Self, PhysicsError> {
        robot.validate().map_err(PhysicsError::Robot)?;
        let mut world = PhysicsWorld::default();
        for object in &scene.objects {
            let mut vertices = Vec::new();
            let mut indices = Vec::new();
            for mesh in &object.meshes {
                let base = vertices.len() as u32;
                vertices.extend_from_slice(&mesh.positions);
                indices.extend(
                    mesh.triangles
                        .iter()
                        .map(|t| [t[0] + base, t[1] + base, t[2] + base]),
                );
            }
            if indices.is_empty() {
                continue;
            }
            let collider = ColliderBuilder::trimesh(vertices, indices)
                .map_err(|e| PhysicsError::Collider {
                    object: object.name.clone(),
                    instance_id: object.instance_id,
                    message: format!("{e:?}"),
                })?
                .user_data(u128::from(object.instance_id));
            world.insert_collider(collider, None);
        }
        let floor_z = scene.floor_z().unwrap_or(0.0);
        let (lo, hi) = scene
            .bounds()
            .unwrap_or((Vec3::splat(-1.0), Vec3::splat(1.0)));
        let half = ((hi - lo) * 0.5).max(Vec3::splat(1.0)) + Vec3::splat(1.0);
        let centre = (lo + hi) * 0.5;
        let floor = ColliderBuilder::cuboid(half.x, half.y, 0.05)
            .translation(Vector::new(centre.x, centre.y, floor_z - 0.05))
            .user_data(u128::from(FLOOR_COLLIDER_ID));
        world.insert_collider(floor, None);
        world.detect_collisions(&(), &());
        Ok(Self {
            world,
            robot_shape: robot.shape(),
            robot,
            floor_z,
            bounds: (lo, hi),
        })
    }

    /// The robot configuration.
    pub fn robot(&self) -> &RobotConfig {
        &self.robot
    }

    /// The floor height the robot stands on, metres.
    pub fn floor_z(&self) -> f32 {
        self.floor_z
    }

    /// Axis-aligned bounds of the scene's geometry, metres.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        self.bounds
    }

    /// The underlying rapier world (colliders, broad phase).
    pub fn world(&self) -> &PhysicsWorld {
        &self.world
    }

    /// The robot's collider shape in the robot frame.
    pub fn robot_shape(&self) -> &SharedShape {
        &self.robot_shape
    }

    fn id_of(&self, handle: ColliderHandle) -> u32 {
        self.world
            .colliders
            .get(handle)
            .map_or(u32::MAX, |c| c.user_data as u32)
    }

    fn check(pose: &RobotPose) -> Result<(), PhysicsError> {
        if pose.is_finite() {
            Ok(())
        } else {
            Err(PhysicsError::InvalidQuery(format!(
                "robot pose {pose:?} is not finite"
            )))
        }
    }

    /// The objects the robot's collider intersects at `pose` (empty when free), sorted by id.
    ///
    /// # Errors
    /// [`PhysicsError::InvalidQuery`] for a non-finite pose.
    pub fn contacts_at(&self, pose: RobotPose) -> Result<Vec<Contact>, PhysicsError> {
        Self::check(&pose)?;
        let p = pose.to_pose(self.floor_z);
        let mut ids: Vec<u32> = self
            .world
            .intersect_shape(p, self.robot_shape.as_ref(), QueryFilter::default())
            .map(|(h, _)| self.id_of(h))
            .collect();
        ids.sort_unstable();
        ids.dedup();
        Ok(ids
            .into_iter()
            .map(|instance_id| Contact { instance_id })
            .collect())
    }

    /// Whether the robot with its footprint grown by `margin_m` (see
    /// [`RobotConfig::inflated`]) touches anything at `pose`: a collision test with a safety
    /// margin.
    ///
    /// # Errors
    /// [`PhysicsError::InvalidQuery`] for a non-finite pose or a negative margin.
    pub fn collides_with_margin(
        &self,
        pose: RobotPose,
        margin_m: f32,
    ) -> Result<bool, PhysicsError> {
        Self::check(&pose)?;
        if !margin_m.is_finite() || margin_m < 0.0 {
            return Err(PhysicsError::InvalidQuery(format!(
                "margin {margin_m} must be finite and >= 0"
            )));
        }
        let shape = self.robot.inflated(margin_m).shape();
        Ok(self
            .world
            .intersect_shape(
                pose.to_pose(self.floor_z),
                shape.as_ref(),
                QueryFilter::default(),
            )
            .next()
            .is_some())
    }

    /// Whether the robot collides with anything at `pose`.
    ///
    /// # Errors
    /// [`PhysicsError::InvalidQuery`] for a non-finite pose.
    pub fn collides_at(&self, pose: RobotPose) -> Result<bool, PhysicsError> {
        Ok(!self.contacts_at(pose)?.is_empty())
    }

    /// Horizontal clearance at `(x, y)`, metres: how far the robot's footprint (at yaw 0) can
    /// be grown in every horizontal direction, within the robot's height band (above the ground
    /// clearance, so the floor does not count), before it touches an obstacle. `0` when the
    /// robot already collides there; `max_m` when nothing is within `max_m`. Found by bisection
    /// on exact intersection tests of the inflated footprint, to 1 mm.
    ///
    /// # Errors
    /// [`PhysicsError::InvalidQuery`] for a non-finite point or `max_m`.
    pub fn clearance(&self, x: f32, y: f32, max_m: f32) -> Result<f32, PhysicsError> {
        let pose = RobotPose::new(x, y, 0.0);
        Self::check(&pose)?;
        if !max_m.is_finite() || max_m < 0.0 {
            return Err(PhysicsError::InvalidQuery(format!(
                "max_m {max_m} must be finite and >= 0"
            )));
        }
        let p = pose.to_pose(self.floor_z);
        let touches = |margin: f32| {
            let shape = self.robot.inflated(margin).shape();
            self.world
                .intersect_shape(p, shape.as_ref(), QueryFilter::default())
                .next()
                .is_some()
        };
        if touches(0.0) {
            return Ok(0.0);
        }
        if !touches(max_m) {
            return Ok(max_m);
        }
        let (mut lo, mut hi) = (0.0f32, max_m);
        while hi - lo > 1e-3 {
            let mid = 0.5 * (lo + hi);
            if touches(mid) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        Ok(lo)
    }

    /// The first collision of the robot driving along `waypoints` (floor positions `(x, y)`):
    /// on each segment it first turns in place to face the segment, then drives straight. Both
    /// motions are swept with continuous shape casts (rotation by a nonlinear cast), not
    /// sampled. `None` when the whole path is free.
    ///
    /// The start heading is that of the first segment (a cylinder robot is yaw-invariant).
    ///
    /// # Errors
    /// [`PhysicsError::InvalidQuery`] for non-finite waypoints.
    pub fn first_collision_along(
        &self,
        waypoints: &[[f32; 2]],
    ) -> Result<Option<PathCollision>, PhysicsError> {
        if let Some(w) = waypoints
            .iter()
            .find(|w| !w[0].is_finite() || !w[1].is_finite())
        {
            return Err(PhysicsError::InvalidQuery(format!(
                "waypoint {w:?} is not finite"
            )));
        }
        let Some(first) = waypoints.first() else {
            return Ok(None);
        };
        let heading = |a: &[f32; 2], b: &[f32; 2], fallback: f32| {
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            if dx * dx + dy * dy > 1e-12 {
                dy.atan2(dx)
            } else {
                fallback
            }
        };
        let mut yaw = waypoints.get(1).map_or(0.0, |b| heading(first, b, 0.0));
        let start = RobotPose::new(first[0], first[1], yaw);
        if let Some(c) = self.contacts_at(start)?.first() {
            return Ok(Some(PathCollision {
                segment: 0,
                distance_m: 0.0,
                pose: start,
                instance_id: c.instance_id,
            }));
        }
        let filter = QueryFilter::default();
        let mut travelled = 0.0;
        for (i, pair) in waypoints.windows(2).enumerate() {
            let (a, b) = (&pair[0], &pair[1]);
            let target_yaw = heading(a, b, yaw);
            // Turn in place (only matters for a non-round footprint).
            let turn = wrap_angle(target_yaw - yaw);
            if turn.abs() > 1e-6
                && matches!(
                    self.robot.footprint,
                    super::robot::RobotFootprint::Box { .. }
                )
            {
                let motion = parry3d::query::NonlinearRigidMotion::new(
                    RobotPose::new(a[0], a[1], yaw).to_pose(self.floor_z),
                    Vec3::ZERO,
                    Vec3::ZERO,
                    Vec3::new(0.0, 0.0, turn),
                );
                if let Some((h, hit)) = self.world.cast_shape_nonlinear(
                    &motion,
                    self.robot_shape.as_ref(),
                    0.0,
                    1.0,
                    true,
                    filter,
                ) {
                    return Ok(Some(PathCollision {
                        segment: i,
                        distance_m: travelled,
                        pose: RobotPose::new(a[0], a[1], yaw + turn * hit.time_of_impact),
                        instance_id: self.id_of(h),
                    }));
                }
            }
            yaw = target_yaw;
            let delta = Vec3::new(b[0] - a[0], b[1] - a[1], 0.0);
            let length = delta.length();
            if length > 0.0 {
                let pose = RobotPose::new(a[0], a[1], yaw).to_pose(self.floor_z);
                let options = parry3d::query::ShapeCastOptions {
                    max_time_of_impact: 1.0,
                    target_distance: 0.0,
                    stop_at_penetration: true,
                    compute_impact_geometry_on_penetration: false,
                };
                if let Some((h, hit)) =
                    self.world
                        .cast_shape(&pose, delta, self.robot_shape.as_ref(), options, filter)
                {
                    let t = hit.time_of_impact;
                    return Ok(Some(PathCollision {
                        segment: i,
                        distance_m: travelled + t * length,
                        pose: RobotPose::new(a[0] + t * delta.x, a[1] + t * delta.y, yaw),
                        instance_id: self.id_of(h),
                    }));
                }
            }
            travelled += length;
        }
        Ok(None)
    }
}

/// Wraps an angle to `(-pi, pi]`.
pub fn wrap_angle(a: f32) -> f32 {
    let two_pi = std::f32::consts::TAU;
    let mut r = a.rem_euclid(two_pi);
    if r > std::f32::consts::PI {
        r -= two_pi;
    }
    r
}
