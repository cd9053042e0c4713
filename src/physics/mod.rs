//! Physics: a rapier3d world of a scene and collision queries for a Stretch-sized robot.
//!
//! Entry points: [`PhysicsScene::new`], [`PhysicsScene::collides_at`],
//! [`PhysicsScene::first_collision_along`], [`PhysicsScene::clearance`], [`RobotConfig`].

mod error;
mod robot;
mod world;

pub use self::error::PhysicsError;
pub use self::robot::{RobotConfig, RobotFootprint, RobotPose};
pub use self::world::{Contact, FLOOR_COLLIDER_ID, PathCollision, PhysicsScene, wrap_angle};
