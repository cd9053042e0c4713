//! The paper's baseline: A*/BFS with line-of-sight smoothing on the point-cloud occupancy grid.

use crate::grid::OccupancyGrid;
use crate::math::Vec2;

use super::error::PlanError;
use super::grid_search::search;
use super::planner::{Goal, PlannedPath, Planner};

/// Plans on an occupancy grid built from the raw point cloud
/// ([`crate::sensor::OccupancyMapBuilder::build`], already inflated by the robot radius).
#[derive(Clone, Debug)]
pub struct BaselinePlanner {
    grid: OccupancyGrid,
    snap_m: f32,
}

impl BaselinePlanner {
    /// A planner on `grid` (`true` = occupied or unobserved).
    pub fn new(grid: OccupancyGrid) -> Self {
        Self { grid, snap_m: 0.0 }
    }

    /// Moves a start or goal in an occupied cell to the nearest free cell within `snap_m`
    /// metres (as [`super::GridPlannerConfig::snap_m`]); non-finite or negative means 0.
    pub fn with_snap(mut self, snap_m: f32) -> Self {
        self.snap_m = if snap_m.is_finite() {
            snap_m.max(0.0)
        } else {
            0.0
        };
        self
    }

    /// The grid it plans on.
    pub fn grid(&self) -> &OccupancyGrid {
        &self.grid
    }
}

impl Planner for BaselinePlanner {
    fn name(&self) -> String {
        format!("baseline {:.0} cm", self.grid.cell_m * 100.0)
    }

    fn plan(&self, start: Vec2, goal: &Goal) -> Result<PlannedPath, PlanError> {
        match goal {
            Goal::Point(g) => search(&self.grid, start, *g, true, self.snap_m),
            Goal::Query(_) => Err(PlanError::NoSemantics(self.name())),
        }
    }
}
