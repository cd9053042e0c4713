//! [`expert_action`]: follow a planned path with the env's actions.

use crate::math::Vec2;
use crate::physics::{RobotPose, wrap_angle};
use crate::plan::PlannedPath;

use super::action::{Action, ActionMode, DiscreteAction};
use super::motion::MotionConfig;

/// The action that follows `path` from `pose`: stop when `at_goal`; otherwise head for the
/// first waypoint more than 5 cm away — turn when it is more than half a turn off the
/// heading, else drive forward (discrete); or turn and drive at once within the velocity
/// limits (continuous); or drive to that waypoint (waypoint mode).
pub fn expert_action(
    mode: ActionMode,
    motion: &MotionConfig,
    pose: RobotPose,
    path: &PlannedPath,
    at_goal: bool,
) -> Action {
    let stop = match mode {
        ActionMode::Discrete => Action::Discrete(DiscreteAction::Stop),
        ActionMode::Continuous => Action::Velocity {
            linear_mps: 0.0,
            angular_radps: 0.0,
            stop: true,
        },
        ActionMode::Waypoint => Action::Waypoint {
            x_m: pose.x,
            y_m: pose.y,
            stop: true,
        },
    };
    if at_goal {
        return stop;
    }
    let p = Vec2::new(pose.x, pose.y);
    let Some(target) = path
        .waypoints
        .iter()
        .skip(1)
        .find(|w| (**w - p).length() > 0.05)
        .or(path.waypoints.last())
    else {
        return stop;
    };
    let d = *target - p;
    let off = wrap_angle(d.y.atan2(d.x) - pose.yaw);
    match mode {
        ActionMode::Waypoint => Action::Waypoint {
            x_m: target.x,
            y_m: target.y,
            stop: false,
        },
        ActionMode::Discrete => {
            let half = 0.5 * motion.turn_deg.to_radians();
            Action::Discrete(if off > half {
                DiscreteAction::TurnLeft
            } else if off < -half {
                DiscreteAction::TurnRight
            } else {
                DiscreteAction::MoveForward
            })
        }
        ActionMode::Continuous => {
            let dt = motion.dt_secs;
            let angular = (off / dt).clamp(-motion.max_angular_radps, motion.max_angular_radps);
            let linear = if off.abs() < 0.5 {
                (d.length() / dt).min(motion.max_linear_mps) * off.cos()
            } else {
                0.0
            };
            Action::Velocity {
                linear_mps: linear.clamp(-motion.max_linear_mps, motion.max_linear_mps),
                angular_radps: angular,
                stop: false,
            }
        }
    }
}
