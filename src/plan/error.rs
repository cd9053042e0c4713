//! Errors of the planners.

use crate::math::Vec2;

/// Why a plan could not be made.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum PlanError {
    /// The start lies outside the planner's grid.
    #[error("start {0:?} lies outside the map")]
    StartOutside(Vec2),
    /// The goal lies outside the planner's grid.
    #[error("goal {0:?} lies outside the map")]
    GoalOutside(Vec2),
    /// The start cell is occupied.
    #[error("start {0:?} is occupied (no room for the robot there)")]
    StartOccupied(Vec2),
    /// The goal cell is occupied.
    #[error("goal {0:?} is occupied (no room for the robot there)")]
    GoalOccupied(Vec2),
    /// No free path joins start and goal.
    #[error("goal {goal:?} is unreachable from {start:?}")]
    Unreachable {
        /// Start.
        start: Vec2,
        /// Goal.
        goal: Vec2,
    },
    /// A text goal names nothing the map knows.
    #[error("unknown query `{query}`{hint}")]
    UnknownQuery {
        /// The query.
        query: String,
        /// Extra help (known labels), starting with "; " or empty.
        hint: String,
    },
    /// This planner's map has no semantics (the occupancy baseline).
    #[error("the {0} planner has no semantic map: give a goal point, not a text query")]
    NoSemantics(String),
    /// The field could not be evaluated (a map's network output or text encoder failed): not
    /// the query's fault.
    #[error("the field failed: {what}: {message}")]
    Field {
        /// What was asked of the field ("SDF gradient", "similarity to `the sofa`", ...).
        what: String,
        /// The underlying failure.
        message: String,
    },
    /// A point or config value is not finite or out of range.
    #[error("invalid input: {0}")]
    Invalid(String),
}
