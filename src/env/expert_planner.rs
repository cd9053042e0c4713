//! [`ExpertPlanner`]: the planner the expert follows, an A* + line-of-sight planner on the
//! occupancy grid of a scene field (the exact ground truth, or the USA-Net map of the scene).

use crate::grid::{OccupancyGrid, segment_is_free};
use crate::math::Vec2;
use crate::plan::{BaselinePlanner, Goal, PlanError, PlannedPath, Planner};

/// A* with line-of-sight smoothing on a fixed occupancy grid (the grid a
/// [`crate::plan::GridPlanner`] builds from a field's SDF), named after its source; on a map,
/// with a tight fallback grid (no clearance buffer) for goals the first grid closes off, and a
/// fine grid on which its discrete steps are checked.
#[derive(Clone, Debug)]
pub struct ExpertPlanner {
    inner: BaselinePlanner,
    fallback: Option<BaselinePlanner>,
    step_grid: Option<OccupancyGrid>,
    name: String,
}

impl ExpertPlanner {
    /// A planner on `grid` (`true` = occupied), called `name` in reports.
    pub fn new(grid: OccupancyGrid, name: impl Into<String>) -> Self {
        Self {
            inner: BaselinePlanner::new(grid),
            fallback: None,
            step_grid: None,
            name: name.into(),
        }
    }

    /// The same planner with a fallback grid: a map's grid with no clearance buffer (the
    /// robot's radius only, as the env's own grid), for goals behind a passage the buffered
    /// grid closes (a gap between furniture a few centimetres wider than the robot).
    pub fn with_fallback(mut self, grid: OccupancyGrid) -> Self {
        self.fallback = Some(BaselinePlanner::new(grid));
        self
    }

    /// The same planner with `grid` (`true` = occupied) as the grid its steps are checked on:
    /// a fine grid of robot-centre positions with a clearance buffer (the
    /// [`crate::plan::Traversability`] grid of a buffered [`crate::plan::GridPlanner`]). A
    /// step checked on the planning grid's cells may end anywhere in a free cell, up to half a
    /// cell diagonal (7 cm for 10 cm cells) closer to an obstacle than the cell's centre, where
    /// the robot touches it; on the fine grid every point of the step keeps most of the buffer.
    pub fn with_step_grid(mut self, grid: OccupancyGrid) -> Self {
        self.step_grid = Some(grid);
        self
    }

    /// The grid its steps are checked on: the step grid, else the planning grid.
    pub fn step_grid(&self) -> &OccupancyGrid {
        self.step_grid.as_ref().unwrap_or(self.inner.grid())
    }

    /// Whether the straight move from `a` to `b` crosses only free cells of
    /// [`Self::step_grid`].
    pub fn step_is_free(&self, a: crate::math::Vec2, b: crate::math::Vec2) -> bool {
        segment_is_free(self.step_grid(), a, b)
    }

    /// The grid it plans on.
    pub fn grid(&self) -> &OccupancyGrid {
        self.inner.grid()
    }

    /// The planner on its grid.
    pub fn primary(&self) -> &BaselinePlanner {
        &self.inner
    }

    /// The planner on the fallback grid, when there is one.
    pub fn fallback(&self) -> Option<&BaselinePlanner> {
        self.fallback.as_ref()
    }
}

impl Planner for ExpertPlanner {
    fn name(&self) -> String {
        self.name.clone()
    }

    fn plan(&self, start: Vec2, goal: &Goal) -> Result<PlannedPath, PlanError> {
        match goal {
            Goal::Point(_) => self.inner.plan(start, goal),
            Goal::Query(_) => Err(PlanError::NoSemantics(self.name.clone())),
        }
    }
}
