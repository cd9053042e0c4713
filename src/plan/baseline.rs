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
}

impl BaselinePlanner {
    /// A planner on `grid` (`true` = occupied or unobserved).
    pub fn new(grid: OccupancyGrid) -> Self {
        Self { grid }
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
            Goal::Point(g) => search(&self.grid, start, *g, true),
            Goal::Query(_) => Err(PlanError::NoSemantics(self.name())),
        }
    }
}
