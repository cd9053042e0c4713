//! [`Action`]: discrete (Habitat ObjectNav) and continuous (velocity) actions.

use serde::{Deserialize, Serialize};

use super::error::EnvError;

/// The action space of an environment.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ActionMode {
    /// [`DiscreteAction`]s (default).
    #[default]
    Discrete,
    /// [`Action::Velocity`].
    Continuous,
    /// [`Action::Waypoint`]: drive to a target point (follow a planner's path).
    Waypoint,
}

/// The four Habitat ObjectNav actions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DiscreteAction {
    /// End the episode (success if near the goal). Index 0.
    Stop,
    /// Drive forward by `forward_m` (0.25 m). Index 1.
    MoveForward,
    /// Turn counter-clockwise by `turn_deg` (30 degrees). Index 2.
    TurnLeft,
    /// Turn clockwise by `turn_deg`. Index 3.
    TurnRight,
}

impl DiscreteAction {
    /// All actions, in index order.
    pub const ALL: [DiscreteAction; 4] = [
        DiscreteAction::Stop,
        DiscreteAction::MoveForward,
        DiscreteAction::TurnLeft,
        DiscreteAction::TurnRight,
    ];

    /// The action of index `i` (0 stop, 1 forward, 2 left, 3 right).
    ///
    /// # Errors
    /// [`EnvError::InvalidAction`] for any other index.
    pub fn from_index(i: i64) -> Result<Self, EnvError> {
        usize::try_from(i)
            .ok()
            .and_then(|i| Self::ALL.get(i).copied())
            .ok_or_else(|| {
                EnvError::InvalidAction(format!(
                    "discrete action index {i}: expected 0 (stop), 1 (forward), 2 (left), 3 (right)"
                ))
            })
    }

    /// The index of this action.
    pub fn index(self) -> usize {
        self as usize
    }
}

impl ActionMode {
    /// `discrete`, `continuous` or `waypoint` (as in the spec files).
    pub fn name(self) -> &'static str {
        match self {
            ActionMode::Discrete => "discrete",
            ActionMode::Continuous => "continuous",
            ActionMode::Waypoint => "waypoint",
        }
    }
}

/// One action.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Action {
    /// A discrete action (discrete mode only).
    Discrete(DiscreteAction),
    /// Drive with these velocities for `dt_secs` (continuous mode only).
    Velocity {
        /// Forward velocity, m/s, within `[-max_linear_mps, max_linear_mps]`.
        linear_mps: f32,
        /// Yaw rate, rad/s (counter-clockwise positive), within `[-max_angular_radps,
        /// max_angular_radps]`.
        angular_radps: f32,
        /// End the episode instead of moving.
        stop: bool,
    },
    /// Drive to the floor point `(x_m, y_m)` (world frame, waypoint mode only): turn in place
    /// towards it at `max_angular_radps`, then drive straight at `max_linear_mps`; the motion
    /// stops at the first contact (every contact is counted).
    Waypoint {
        /// Target x, metres (world frame), within the scene's bounds.
        x_m: f32,
        /// Target y, metres (world frame), within the scene's bounds.
        y_m: f32,
        /// End the episode instead of moving.
        stop: bool,
    },
}

impl Action {
    /// Checks the action against the mode and limits. Nothing is clamped: out of range is an
    /// error.
    ///
    /// # Errors
    /// [`EnvError::InvalidAction`] naming the component and the allowed range.
    pub fn validate(
        &self,
        mode: ActionMode,
        max_linear_mps: f32,
        max_angular_radps: f32,
    ) -> Result<(), EnvError> {
        match (self, mode) {
            (Action::Discrete(_), ActionMode::Discrete) => Ok(()),
            (
                Action::Velocity {
                    linear_mps,
                    angular_radps,
                    ..
                },
                ActionMode::Continuous,
            ) => {
                let check = |name: &str, v: f32, max: f32| {
                    if v.is_finite() && v.abs() <= max {
                        Ok(())
                    } else {
                        Err(EnvError::InvalidAction(format!(
                            "{name} = {v}: expected a finite value in [-{max}, {max}]"
                        )))
                    }
                };
                check("linear_mps", *linear_mps, max_linear_mps)?;
                check("angular_radps", *angular_radps, max_angular_radps)
            }
            (Action::Waypoint { x_m, y_m, .. }, ActionMode::Waypoint) => {
                if x_m.is_finite() && y_m.is_finite() {
                    Ok(())
                } else {
                    Err(EnvError::InvalidAction(format!(
                        "waypoint ({x_m}, {y_m}): expected finite coordinates"
                    )))
                }
            }
            (a, mode) => Err(EnvError::InvalidAction(format!(
                "{} action in a {}-action env: expected a {} action",
                a.kind(),
                mode.name(),
                match mode {
                    ActionMode::Discrete => "discrete",
                    ActionMode::Continuous => "velocity",
                    ActionMode::Waypoint => "waypoint",
                }
            ))),
        }
    }

    /// `discrete`, `velocity` or `waypoint`.
    pub fn kind(&self) -> &'static str {
        match self {
            Action::Discrete(_) => "discrete",
            Action::Velocity { .. } => "velocity",
            Action::Waypoint { .. } => "waypoint",
        }
    }

    /// Whether this action ends the episode.
    pub fn is_stop(&self) -> bool {
        matches!(
            self,
            Action::Discrete(DiscreteAction::Stop)
                | Action::Velocity { stop: true, .. }
                | Action::Waypoint { stop: true, .. }
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn indices_round_trip() {
        for a in DiscreteAction::ALL {
            assert_eq!(DiscreteAction::from_index(a.index() as i64).unwrap(), a);
        }
        assert!(DiscreteAction::from_index(4).is_err());
        assert!(DiscreteAction::from_index(-1).is_err());
    }

    #[test]
    fn nan_and_out_of_range_are_errors() {
        let v = |l, a| Action::Velocity {
            linear_mps: l,
            angular_radps: a,
            stop: false,
        };
        let m = ActionMode::Continuous;
        assert!(v(0.3, 1.9).validate(m, 0.3, 1.9).is_ok());
        assert!(v(f32::NAN, 0.0).validate(m, 0.3, 1.9).is_err());
        assert!(v(0.31, 0.0).validate(m, 0.3, 1.9).is_err());
        assert!(v(0.0, -2.0).validate(m, 0.3, 1.9).is_err());
        assert!(
            Action::Discrete(DiscreteAction::Stop)
                .validate(m, 0.3, 1.9)
                .is_err()
        );
    }
}
