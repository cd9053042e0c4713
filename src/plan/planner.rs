//! The [`Planner`] trait, goals and paths.

use crate::math::Vec2;

use super::error::PlanError;

/// Where to go: a floor point, or a text query resolved by the planner's map.
#[derive(Clone, Debug, PartialEq)]
pub enum Goal {
    /// A floor position `(x, y)`, metres.
    Point(Vec2),
    /// Free text, such as "the fridge" or "where I can wash dishes".
    Query(String),
}

/// A planned path on the floor.
#[derive(Clone, Debug, PartialEq)]
pub struct PlannedPath {
    /// Waypoints `(x, y)` from the start to the goal, metres.
    pub waypoints: Vec<Vec2>,
    /// The goal the planner chose (the query's best reachable point for text goals).
    pub goal: Vec2,
}

impl PlannedPath {
    /// Total length, metres.
    pub fn length_m(&self) -> f32 {
        self.waypoints
            .windows(2)
            .map(|w| (w[1] - w[0]).length())
            .sum()
    }

    /// Waypoints as `[x, y]` arrays (the form physics sweeps take).
    pub fn as_arrays(&self) -> Vec<[f32; 2]> {
        self.waypoints.iter().map(|p| [p.x, p.y]).collect()
    }
}

/// A motion planner on the floor plane.
pub trait Planner {
    /// A short name for tables ("baseline 10 cm", "grid 20 cm", "gradient").
    fn name(&self) -> String;

    /// Plans from `start` to `goal`.
    ///
    /// # Errors
    /// [`PlanError`] when start or goal is outside or occupied, the goal is unreachable, or a
    /// text goal is unknown to the planner's map.
    fn plan(&self, start: Vec2, goal: &Goal) -> Result<PlannedPath, PlanError>;
}
