//! Shared grid search: A* with line-of-sight smoothing between two floor points on an
//! occupancy grid, with typed errors.

use crate::grid::{Cell, OccupancyGrid, astar, smooth_path};
use crate::math::Vec2;

use super::error::PlanError;
use super::planner::PlannedPath;

/// The free cell of `grid` containing `p`, or the matching error.
pub(crate) fn free_cell(grid: &OccupancyGrid, p: Vec2, is_start: bool) -> Result<Cell, PlanError> {
    if !p.is_finite() {
        return Err(PlanError::Invalid(format!("point {p:?} is not finite")));
    }
    let Some(cell) = grid.cell_at(p) else {
        return Err(if is_start {
            PlanError::StartOutside(p)
        } else {
            PlanError::GoalOutside(p)
        });
    };
    if !grid.is_free(cell) {
        return Err(if is_start {
            PlanError::StartOccupied(p)
        } else {
            PlanError::GoalOccupied(p)
        });
    }
    Ok(cell)
}

/// A* from `start` to `goal`, smoothed by line of sight when `smooth`; the exact start and goal
/// points replace their cells' centres at the ends.
pub(crate) fn search(
    grid: &OccupancyGrid,
    start: Vec2,
    goal: Vec2,
    smooth: bool,
) -> Result<PlannedPath, PlanError> {
    let s = free_cell(grid, start, true)?;
    let g = free_cell(grid, goal, false)?;
    let cells = astar(grid, s, g).ok_or(PlanError::Unreachable { start, goal })?;
    let cells = if smooth {
        smooth_path(grid, &cells)
    } else {
        cells
    };
    let mut waypoints: Vec<Vec2> = cells.iter().map(|&c| grid.cell_center(c)).collect();
    if let Some(first) = waypoints.first_mut() {
        *first = start;
    }
    if let Some(last) = waypoints.last_mut() {
        *last = goal;
    }
    if waypoints.len() == 1 {
        waypoints.push(goal);
    }
    Ok(PlannedPath { waypoints, goal })
}
