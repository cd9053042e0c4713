//! Shared grid search: A* with line-of-sight smoothing between two floor points on an
//! occupancy grid, with typed errors.

use crate::grid::{Cell, OccupancyGrid, astar, smooth_path};
use crate::math::Vec2;

use super::error::PlanError;
use super::planner::PlannedPath;

/// The free cell of `grid` containing `p`, or the matching error. With `snap_m > 0`, a
/// point in an occupied cell takes the nearest free cell (centre distance, ties by index)
/// within `snap_m` instead.
pub(crate) fn free_cell(
    grid: &OccupancyGrid,
    p: Vec2,
    is_start: bool,
    snap_m: f32,
) -> Result<Cell, PlanError> {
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
    if grid.is_free(cell) {
        return Ok(cell);
    }
    let reach = (snap_m / grid.cell_m).ceil() as usize;
    let mut best: Option<(f32, Cell)> = None;
    if snap_m > 0.0 {
        for y in cell.1.saturating_sub(reach)..=(cell.1 + reach).min(grid.height - 1) {
            for x in cell.0.saturating_sub(reach)..=(cell.0 + reach).min(grid.width - 1) {
                if !grid.is_free((x, y)) {
                    continue;
                }
                let d = (grid.cell_center((x, y)) - p).length();
                if d <= snap_m && best.is_none_or(|(b, _)| d < b) {
                    best = Some((d, (x, y)));
                }
            }
        }
    }
    match best {
        Some((_, c)) => Ok(c),
        None => Err(if is_start {
            PlanError::StartOccupied(p)
        } else {
            PlanError::GoalOccupied(p)
        }),
    }
}

/// A* from `start` to `goal`, smoothed by line of sight when `smooth`; the exact start and goal
/// points replace their cells' centres at the ends.
///
/// With `snap_m > 0` a start or goal in an occupied cell is moved to the nearest free cell
/// within `snap_m`: the path then starts at the exact start and ends at that cell's centre.
pub(crate) fn search(
    grid: &OccupancyGrid,
    start: Vec2,
    goal: Vec2,
    smooth: bool,
    snap_m: f32,
) -> Result<PlannedPath, PlanError> {
    let s = free_cell(grid, start, true, snap_m)?;
    let g = free_cell(grid, goal, false, snap_m)?;
    let goal_snapped = grid.cell_at(goal) != Some(g);
    let goal = if goal_snapped {
        grid.cell_center(g)
    } else {
        goal
    };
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
