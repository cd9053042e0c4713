//! The robot's collision shape: a Hello Robot Stretch-sized body.

use rapier3d::prelude::SharedShape;
use serde::{Deserialize, Serialize};

use crate::math::{Quat, Vec3};
use parry3d::math::Pose;

/// The footprint of the robot's collider.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum RobotFootprint {
    /// A vertical cylinder: yaw-invariant, the usual assumption of grid planners.
    Cylinder {
        /// Radius, metres. Default 0.28 m: Stretch's in-place turning radius.
        radius_m: f32,
    },
    /// A box footprint that turns with the robot's yaw (+X is the driving direction).
    Box {
        /// Length along the driving direction, metres (Stretch: 0.342 m).
        length_m: f32,
        /// Width, metres (Stretch: 0.325 m).
        width_m: f32,
    },
}

/// Configuration of the robot's collider. Defaults: Stretch-sized (cylinder of radius 0.28 m,
/// 1.4 m tall, 2 cm above the floor so the floor itself never counts as a collision).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RobotConfig {
    /// Footprint shape and size.
    pub footprint: RobotFootprint,
    /// Height of the collider, metres. Default 1.4 m.
    pub height_m: f32,
    /// Gap between the floor and the bottom of the collider, metres: obstacles lower than this
    /// (thin rugs, floor seams) are driven over. Default 0.02 m.
    pub ground_clearance_m: f32,
}

impl Default for RobotConfig {
    fn default() -> Self {
        Self {
            footprint: RobotFootprint::Cylinder { radius_m: 0.28 },
            height_m: 1.4,
            ground_clearance_m: 0.02,
        }
    }
}

impl RobotConfig {
    /// A cylinder robot of the given radius (other fields default).
    pub fn cylinder(radius_m: f32) -> Self {
        Self {
            footprint: RobotFootprint::Cylinder { radius_m },
            ..Self::default()
        }
    }

    /// Hello Robot Stretch's box footprint, 0.342 m x 0.325 m (other fields default).
    pub fn stretch_box() -> Self {
        Self {
            footprint: RobotFootprint::Box {
                length_m: 0.342,
                width_m: 0.325,
            },
            ..Self::default()
        }
    }

    /// The radius of the circle that contains the footprint at any yaw, metres.
    pub fn bounding_radius_m(&self) -> f32 {
        match self.footprint {
            RobotFootprint::Cylinder { radius_m } => radius_m,
            RobotFootprint::Box { length_m, width_m } => {
                0.5 * (length_m * length_m + width_m * width_m).sqrt()
            }
        }
    }

    /// Checks that every size is finite and positive.
    pub fn validate(&self) -> Result<(), String> {
        if !self.height_m.is_finite() || self.height_m <= 0.0 {
            return Err(format!(
                "robot `height_m` must be finite and positive, found {}",
                self.height_m
            ));
        }
        if !self.ground_clearance_m.is_finite() || self.ground_clearance_m < 0.0 {
            return Err(format!(
                "robot `ground_clearance_m` must be finite and >= 0, found {}",
                self.ground_clearance_m
            ));
        }
        let ok = match self.footprint {
            RobotFootprint::Cylinder { radius_m } => radius_m.is_finite() && radius_m > 0.0,
            RobotFootprint::Box { length_m, width_m } => {
                length_m.is_finite() && width_m.is_finite() && length_m > 0.0 && width_m > 0.0
            }
        };
        if ok {
            Ok(())
        } else {
            Err("robot footprint sizes must be finite and positive".into())
        }
    }

    /// The same robot with its footprint grown by `margin_m` on every side (a box footprint
    /// becomes a rounded box, the exact Minkowski inflation).
    pub fn inflated(&self, margin_m: f32) -> InflatedRobot {
        InflatedRobot {
            robot: *self,
            margin_m,
        }
    }

    /// The collider in the robot frame: origin on the floor at the robot's centre, Z up,
    /// +X forward.
    pub fn shape(&self) -> SharedShape {
        self.inflated(0.0).shape()
    }
}

/// A robot footprint grown by a margin (see [`RobotConfig::inflated`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InflatedRobot {
    robot: RobotConfig,
    margin_m: f32,
}

impl InflatedRobot {
    /// The inflated collider in the robot frame.
    pub fn shape(&self) -> SharedShape {
        let half_h = 0.5 * self.robot.height_m;
        let centre = Vec3::new(0.0, 0.0, self.robot.ground_clearance_m + half_h);
        let m = self.margin_m;
        let (pose, part) = match self.robot.footprint {
            // parry's cylinder axis is its local Y: turn it to Z.
            RobotFootprint::Cylinder { radius_m } => (
                Pose::from_parts(centre, Quat::from_rotation_x(std::f32::consts::FRAC_PI_2)),
                SharedShape::cylinder(half_h, radius_m + m),
            ),
            RobotFootprint::Box { length_m, width_m } if m > 0.0 => {
                // Exact Minkowski sum of the rectangle and a disc of radius m, extruded over
                // the height band: two crossed boxes and four corner cylinders.
                let (hx, hy) = (0.5 * length_m, 0.5 * width_m);
                let upright = Quat::from_rotation_x(std::f32::consts::FRAC_PI_2);
                let mut parts = vec![
                    (
                        Pose::from_translation(centre),
                        SharedShape::cuboid(hx + m, hy, half_h),
                    ),
                    (
                        Pose::from_translation(centre),
                        SharedShape::cuboid(hx, hy + m, half_h),
                    ),
                ];
                for (sx, sy) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
                    parts.push((
                        Pose::from_parts(centre + Vec3::new(sx * hx, sy * hy, 0.0), upright),
                        SharedShape::cylinder(half_h, m),
                    ));
                }
                return SharedShape::compound(parts);
            }
            RobotFootprint::Box { length_m, width_m } => (
                Pose::from_translation(centre),
                SharedShape::cuboid(0.5 * length_m, 0.5 * width_m, half_h),
            ),
        };
        SharedShape::compound(vec![(pose, part)])
    }
}

/// The robot's pose on the floor: position `(x, y)` and heading `yaw` (radians about +Z).
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct RobotPose {
    /// X, metres.
    pub x: f32,
    /// Y, metres.
    pub y: f32,
    /// Heading, radians counter-clockwise from +X.
    pub yaw: f32,
}

impl RobotPose {
    /// A pose.
    pub fn new(x: f32, y: f32, yaw: f32) -> Self {
        Self { x, y, yaw }
    }

    /// The parry pose of the robot frame standing on the floor at `floor_z`.
    pub fn to_pose(&self, floor_z: f32) -> Pose {
        Pose::from_parts(
            Vec3::new(self.x, self.y, floor_z),
            Quat::from_rotation_z(self.yaw),
        )
    }

    /// Whether every component is finite.
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.yaw.is_finite()
    }
}
