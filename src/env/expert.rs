//! [`expert_action`]: follow a planned path with the env's actions.

use crate::math::Vec2;
use crate::physics::{RobotPose, wrap_angle};
use crate::plan::PlannedPath;

use super::action::{Action, ActionMode, DiscreteAction};
use super::motion::MotionConfig;

/// The action that follows `path` from `pose`: stop when `at_goal`; otherwise
/// - discrete: head for the point one forward step along the path from the robot's nearest
///   point on it (pure pursuit with the step as look-ahead): turn when it is more than half
///   a turn off the heading, else drive forward. Each step then ends on the path, neither
///   overshooting a corner nor swinging between two close waypoints;
/// - continuous: the same with one step's reach (`max_linear_mps * dt_secs`) as look-ahead,
///   turning and driving at once within the velocity limits;
/// - waypoint: drive to the first waypoint more than 5 cm away.
pub fn expert_action(
    mode: ActionMode,
    motion: &MotionConfig,
    pose: RobotPose,
    path: &PlannedPath,
    at_goal: bool,
) -> Action {
    expert_action_checked(mode, motion, pose, path, at_goal, &|_, _| true)
}

/// As [`expert_action`], with discrete forward steps checked by `step_is_free(from, to)`
/// (e.g. [`crate::grid::segment_is_free`] on the expert's grid): of the two headings within a
/// turn of the target (the current one and the next towards the target), the better aligned
/// whose step is free is taken — driving forward on the current one, turning towards the
/// other; when neither step is free, the better aligned anyway. So in a tight corridor the
/// robot turns back onto the path instead of drifting into a wall by the 30-degree heading
/// grid, and a blocked heading never makes it swing between two turns.
pub fn expert_action_checked(
    mode: ActionMode,
    motion: &MotionConfig,
    pose: RobotPose,
    path: &PlannedPath,
    at_goal: bool,
    step_is_free: &dyn Fn(Vec2, Vec2) -> bool,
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
    let look_ahead_m = match mode {
        ActionMode::Discrete => Some(motion.forward_m),
        ActionMode::Continuous => Some(motion.max_linear_mps * motion.dt_secs),
        ActionMode::Waypoint => None,
    };
    let target = match look_ahead_m {
        Some(l) => look_ahead_point(&path.waypoints, p, l),
        None => path
            .waypoints
            .iter()
            .skip(1)
            .find(|w| (**w - p).length() > 0.05)
            .or(path.waypoints.last())
            .copied(),
    };
    let Some(target) = target else {
        return stop;
    };
    let d = target - p;
    let off = wrap_angle(d.y.atan2(d.x) - pose.yaw);
    match mode {
        ActionMode::Waypoint => Action::Waypoint {
            x_m: target.x,
            y_m: target.y,
            stop: false,
        },
        ActionMode::Discrete => {
            let turn = motion.turn_deg.to_radians();
            let toward = if off >= 0.0 {
                DiscreteAction::TurnLeft
            } else {
                DiscreteAction::TurnRight
            };
            if off.abs() >= turn {
                return Action::Discrete(toward);
            }
            // The current heading and the next one towards the target, better aligned first.
            let step_free =
                |yaw: f32| step_is_free(p, p + Vec2::new(yaw.cos(), yaw.sin()) * motion.forward_m);
            let next_yaw = pose.yaw + turn * off.signum();
            let current_first = off.abs() <= 0.5 * turn;
            let (first, second) = if current_first {
                ((DiscreteAction::MoveForward, pose.yaw), (toward, next_yaw))
            } else {
                ((toward, next_yaw), (DiscreteAction::MoveForward, pose.yaw))
            };
            Action::Discrete(if step_free(first.1) || !step_free(second.1) {
                first.0
            } else {
                second.0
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

/// The point `look_ahead_m` further along the polyline `waypoints` than its nearest point to
/// `p` (the first segment's on ties), or the polyline's end when less is left; `None` for an
/// empty polyline.
fn look_ahead_point(waypoints: &[Vec2], p: Vec2, look_ahead_m: f32) -> Option<Vec2> {
    let (&first, rest) = waypoints.split_first()?;
    if rest.is_empty() {
        return Some(first);
    }
    // The nearest point: segment index and the arc position along that segment.
    let mut best = (f32::INFINITY, 0usize, 0.0f32);
    for (i, w) in waypoints.windows(2).enumerate() {
        let (a, b) = (w[0], w[1]);
        let ab = b - a;
        let len2 = ab.dot(ab);
        let t = if len2 > 0.0 {
            ((p - a).dot(ab) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let dist = (a + ab * t - p).length();
        if dist < best.0 {
            best = (dist, i, t * len2.sqrt());
        }
    }
    let (_, start, along) = best;
    let mut left = look_ahead_m + along;
    for w in waypoints[start..].windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = (b - a).length();
        if left <= len && len > 0.0 {
            return Some(a + (b - a) * (left / len));
        }
        left -= len;
    }
    waypoints.last().copied()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn look_ahead_walks_the_path_from_the_nearest_point() {
        let path = [
            Vec2::new(0.0, 0.0),
            Vec2::new(0.05, 0.0),
            Vec2::new(0.05, 1.0),
        ];
        // From just off the first corner: 0.25 m along, past the 5 cm stub and up the leg.
        let t = look_ahead_point(&path, Vec2::new(0.0, 0.0), 0.25).unwrap();
        assert!((t - Vec2::new(0.05, 0.2)).length() < 1e-5, "{t:?}");
        // From beside the second leg: its projection plus 0.25 m.
        let t = look_ahead_point(&path, Vec2::new(0.1, 0.5), 0.25).unwrap();
        assert!((t - Vec2::new(0.05, 0.75)).length() < 1e-5, "{t:?}");
        // Near the end: the end.
        let t = look_ahead_point(&path, Vec2::new(0.05, 0.9), 0.25).unwrap();
        assert_eq!(t, Vec2::new(0.05, 1.0));
        assert_eq!(look_ahead_point(&[], Vec2::ZERO, 0.25), None);
    }

    #[test]
    fn discrete_expert_does_not_turn_back_to_a_waypoint_just_behind() {
        // The robot has just passed its snapped start cell (7 cm behind): it keeps driving
        // along the path instead of turning round for the cell.
        let motion = MotionConfig::default();
        let pose = RobotPose {
            x: 7.33,
            y: 2.07,
            yaw: -20f32.to_radians(),
        };
        let path = PlannedPath {
            waypoints: vec![
                Vec2::new(7.33, 2.07),
                Vec2::new(7.30, 2.00),
                Vec2::new(10.4, 2.2),
            ],
            goal: Vec2::new(10.4, 2.2),
        };
        let a = expert_action(ActionMode::Discrete, &motion, pose, &path, false);
        assert_eq!(a, Action::Discrete(DiscreteAction::MoveForward));
    }

    #[test]
    fn discrete_expert_turns_back_onto_the_path_when_its_step_is_blocked() {
        // A corridor along +x whose free band is y in [-0.08, 0.05]: the robot at y = 0
        // heading 14 degrees left of it would drift 6 cm out.
        let motion = MotionConfig::default();
        let pose = RobotPose {
            x: 0.0,
            y: 0.0,
            yaw: 14f32.to_radians(),
        };
        let path = PlannedPath {
            waypoints: vec![Vec2::ZERO, Vec2::new(3.0, 0.0)],
            goal: Vec2::new(3.0, 0.0),
        };
        let corridor = |_: Vec2, b: Vec2| (-0.08..=0.05).contains(&b.y);
        let act = |pose: RobotPose, free: &dyn Fn(Vec2, Vec2) -> bool| {
            expert_action_checked(ActionMode::Discrete, &motion, pose, &path, false, free)
        };
        // Unchecked: forward (within half a turn). Checked: turn right, onto -16 degrees.
        assert_eq!(
            act(pose, &|_, _| true),
            Action::Discrete(DiscreteAction::MoveForward)
        );
        assert_eq!(
            act(pose, &corridor),
            Action::Discrete(DiscreteAction::TurnRight)
        );
        // There, -16 degrees is the worse aligned heading but the free one: forward, no
        // turning back.
        let turned = RobotPose {
            yaw: -16f32.to_radians(),
            ..pose
        };
        assert_eq!(
            act(turned, &corridor),
            Action::Discrete(DiscreteAction::MoveForward)
        );
        // Both blocked: the better aligned heading anyway.
        assert_eq!(
            act(pose, &|_, _| false),
            Action::Discrete(DiscreteAction::MoveForward)
        );
        assert_eq!(
            act(turned, &|_, _| false),
            Action::Discrete(DiscreteAction::TurnLeft)
        );
    }
}
