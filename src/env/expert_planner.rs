//! [`ExpertPlanner`]: the planner the expert follows, an A* + line-of-sight planner on the
//! occupancy grid of a scene field (the exact ground truth, or the USA-Net map of the scene).

use crate::grid::OccupancyGrid;
use crate::math::Vec2;
use crate::plan::{BaselinePlanner, Goal, PlanError, PlannedPath, Planner};

/// A* with line-of-sight smoothing on a fixed occupancy grid (the grid a
/// [`crate::plan::GridPlanner`] builds from a field's SDF), named after its source.
#[derive(Clone, Debug)]
pub struct ExpertPlanner {
    inner: BaselinePlanner,
    name: String,
}

impl ExpertPlanner {
    /// A planner on `grid` (`true` = occupied), called `name` in reports.
    pub fn new(grid: OccupancyGrid, name: impl Into<String>) -> Self {
        Self {
            inner: BaselinePlanner::new(grid),
            name: name.into(),
        }
    }

    /// The grid it plans on.
    pub fn grid(&self) -> &OccupancyGrid {
        self.inner.grid()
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
