//! Motion planners on the floor plane, behind one [`Planner`] trait.
//!
//! - [`BaselinePlanner`]: the paper's baseline, A* + line-of-sight smoothing on the point-cloud
//!   occupancy grid.
//! - [`GridPlanner`]: an occupancy grid from a [`SceneField`]'s SDF (the USA-Net map, or the exact
//!   [`GroundTruthField`]), A*, smoothing; text goals resolved by similarity.
//! - [`Traversability`]: where the robot's centre may stand, from the SDF at every height the
//!   robot occupies and the map's observed free space; what the grid planners read.
//! - [`GradientPlanner`]: the grid path optimised with Adam through a [`DifferentiableField`]
//!   (the paper's four losses).
//! - [`map_instances`]: a map's objects as instances, behind instance goals ("the lamp next to
//!   the bed") and room goals ("go to the kitchen") on a map.

mod baseline;
mod differentiable;
mod error;
mod field;
mod gradient_planner;
mod grid_planner;
mod grid_search;
mod planner;
mod structured_goal;
mod trained_field;
mod traversability;

pub use self::baseline::BaselinePlanner;
pub use self::differentiable::{DifferentiableField, ValuesAndGradients};
pub use self::error::PlanError;
pub use self::field::{GroundTruthField, SceneField};
pub use self::gradient_planner::{
    GradientLoss, GradientPlan, GradientPlanner, GradientPlannerConfig, PathSource,
};
pub use self::grid_planner::{GridPlanner, GridPlannerConfig};
pub(crate) use self::grid_search::free_cell;
pub use self::planner::{Goal, PlannedPath, Planner};
pub use self::structured_goal::{
    INSTANCE_LINK_M, INSTANCE_MIN_SAMPLES, MapInstance, map_instances,
};
pub use self::traversability::{
    CellEvidence, Footprint, RaisedFloorConfig, Traversability, TraversabilityConfig,
    TraversabilityStats,
};
/// Re-exported from [`crate::map`], where maps build it.
pub use crate::map::Vocabulary;
