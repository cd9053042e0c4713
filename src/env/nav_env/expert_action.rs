//! The expert: the goal point, planning to the goal region, and the expert's action.

use super::state::NavEnv;
use crate::env::action::{Action, ActionMode};
use crate::env::error::{EnvError, Result};
use crate::math::Vec2;
use crate::plan::{Goal, PlannedPath, Planner};

impl NavEnv {
    /// The centre of the cell within 2 cells of `p` with the smallest geodesic distance to
    /// the goal plus offset.
    fn nearest_reachable_cell(&self, p: Vec2) -> Result<Vec2, EnvError> {
        let e = self
            .episode
            .as_ref()
            .ok_or(EnvError::NeedsReset("before reset"))?;
        self.ctx
            .nearest_geodesic_cell(&e.goal.field, p)
            .map(|(c, _)| self.ctx.grid().cell_center(c))
            .ok_or_else(|| EnvError::Unreachable {
                label: e.goal.label.clone(),
                from: Some([p.x, p.y]),
            })
    }

    /// The point of the goal region geodesically nearest to the robot (followed down the
    /// distance field).
    ///
    /// # Errors
    /// [`EnvError::NeedsReset`] before the first reset, [`EnvError::Unreachable`] when the
    /// robot has no reachable cell.
    pub fn goal_point(&self) -> Result<Vec2, EnvError> {
        let e = self
            .episode
            .as_ref()
            .ok_or(EnvError::NeedsReset("before reset"))?;
        let grid = self.ctx.grid();
        let field = &e.goal.field;
        let p = Vec2::new(e.pose.x, e.pose.y);
        let start = self.nearest_reachable_cell(p)?;
        let mut c = grid.cell_at(start).ok_or_else(|| EnvError::Unreachable {
            label: e.goal.label.clone(),
            from: Some([p.x, p.y]),
        })?;
        while field.data[grid.index(c)] > 0.0 {
            let here = field.data[grid.index(c)];
            let next = grid
                .neighbours8(c)
                .filter(|(n, _)| grid.can_step(c, *n))
                .map(|(n, _)| (n, field.data[grid.index(n)]))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            match next {
                Some((n, d)) if d < here => c = n,
                _ => break,
            }
        }
        Ok(grid.cell_center(c))
    }

    /// Plans from the robot to the nearest point of the goal region with `planner`.
    ///
    /// # Errors
    /// [`EnvError::NeedsReset`] before the first reset; the planner's errors.
    pub fn plan(&self, planner: &dyn Planner) -> Result<PlannedPath> {
        let pose = self.pose().ok_or(EnvError::NeedsReset("before reset"))?;
        let goal = self.goal_point()?;
        let p = Vec2::new(pose.x, pose.y);
        match planner.plan(p, &Goal::Point(goal)) {
            Ok(path) => Ok(path),
            // The robot stands on a cell the (conservative) grid calls occupied: plan from the
            // nearest cell that leads to the goal, and start the path at the robot.
            Err(crate::plan::PlanError::StartOccupied(_)) => {
                let start = self.nearest_reachable_cell(p)?;
                let mut path = planner.plan(start, &Goal::Point(goal))?;
                path.waypoints.insert(0, p);
                Ok(path)
            }
            Err(e) => Err(e.into()),
        }
    }

    /// Plans with the expert's planner (the spec's expert source, see
    /// [`SceneContext::expert_planner`]) from the robot to the goal region: on its grid, or,
    /// when that grid reaches no cell of the goal region, on its fallback grid (a map's grid
    /// without the clearance buffer). The path ends in the region cell chosen by
    /// [`Self::expert_goal_cell`] and goes on into the region as far as the expert's step grid
    /// is free.
    ///
    /// # Errors
    /// As [`NavEnv::plan`]; [`EnvError::ExpertNoPath`] when no grid has a free cell near the
    /// robot or reaches the goal region.
    pub fn expert_plan(&self) -> Result<PlannedPath> {
        let expert = self.ctx.expert_planner()?;
        let first = self.expert_plan_on(expert.primary(), "its grid");
        let mut path = match (first, expert.fallback()) {
            (Err(EnvError::Plan(_) | EnvError::ExpertNoPath { .. }), Some(fallback)) => {
                self.expert_plan_on(fallback, "its fallback grid without the buffer")
            }
            (r, _) => r,
        }?;
        extend_into_goal(expert.step_grid(), &mut path, GOAL_EXTENSION_M);
        Ok(path)
    }

    /// The expert's next action: stop once within the success distance of the goal, else
    /// follow [`Self::expert_plan`] ([`crate::env::expert_action_checked`], discrete steps checked
    /// on the expert's step grid).
    ///
    /// # Errors
    /// As [`Self::expert_plan`]: [`EnvError::ExpertNoPath`] or a planner error when the expert
    /// gives up.
    pub fn expert_action(&self) -> Result<Action> {
        let info = self.info().ok_or(EnvError::NeedsReset("before reset"))?;
        let pose = self.pose().ok_or(EnvError::NeedsReset("before reset"))?;
        let mode = self.spec.action_mode;
        let motion = self.spec.motion;
        if info.distance_to_goal_m <= self.spec.task.success_distance_m {
            let none = PlannedPath {
                waypoints: Vec::new(),
                goal: Vec2::ZERO,
            };
            return Ok(crate::env::expert::expert_action(
                mode, &motion, pose, &none, true,
            ));
        }
        let path = self.expert_plan()?;
        let expert = self.ctx.expert_planner()?;
        let free = |a: Vec2, b: Vec2| expert.step_is_free(a, b);
        Ok(crate::env::expert::expert_action_checked(
            mode, &motion, pose, &path, false, &free,
        ))
    }

    /// A* with line-of-sight smoothing on `planner`'s grid (called `grid_name` in errors)
    /// from the robot to [`Self::expert_goal_cell`]. The robot may stand where the
    /// (conservative) grid is occupied: the path starts at the grid's nearest free cell (and
    /// then at the robot).
    fn expert_plan_on(
        &self,
        planner: &crate::plan::BaselinePlanner,
        grid_name: &str,
    ) -> Result<PlannedPath> {
        let grid = planner.grid();
        let pose = self.pose().ok_or(EnvError::NeedsReset("before reset"))?;
        let p = Vec2::new(pose.x, pose.y);
        let no_path = |what: String| EnvError::ExpertNoPath {
            grid: format!("{grid_name}, {}", self.expert_planner_name()),
            what,
        };
        let start = match crate::plan::free_cell(grid, p, true, 0.5) {
            Ok(c) if grid.cell_at(p) == Some(c) => p,
            Ok(c) => grid.cell_center(c),
            Err(_) => {
                return Err(no_path(format!(
                    "has no free cell within 0.5 m of the robot at ({:.2}, {:.2})",
                    p.x, p.y
                )));
            }
        };
        let target = self.expert_goal_cell(grid, start)?.ok_or_else(|| {
            no_path(format!(
                "reaches no cell of the goal region of `{}` from ({:.2}, {:.2})",
                self.goal().map_or("?", |g| g.label.as_str()),
                start.x,
                start.y
            ))
        })?;
        let mut path = planner.plan(start, &Goal::Point(target))?;
        if start != p {
            path.waypoints.insert(0, p);
        }
        Ok(path)
    }

    /// The centre of the cell of `grid` the expert aims for from `start`: among the goal
    /// region's cells that `grid` reaches, the one with the least path length plus
    /// [`SHALLOW_COST`] per metre its centre lies less than [`APPROACH_DEPTH_M`] inside the
    /// success distance (with discrete actions; else the nearest region cell). A cell on the
    /// region's edge leaves the robot, a few centimetres off its centre, just outside the
    /// success distance, and where the map's buffer closes the space in front of the object
    /// no free step leads further in: the expert then drove into the object (3 of 50 episodes
    /// on office_1). `None` when `grid` reaches no region cell.
    ///
    /// # Errors
    /// [`EnvError::NeedsReset`] before the first reset.
    fn expert_goal_cell(
        &self,
        grid: &crate::grid::OccupancyGrid,
        start: Vec2,
    ) -> Result<Option<Vec2>, EnvError> {
        let e = self
            .episode
            .as_ref()
            .ok_or(EnvError::NeedsReset("before reset"))?;
        let Some(from) = grid.cell_at(start) else {
            return Ok(None);
        };
        let env_grid = self.ctx.grid();
        let dist = crate::grid::distance_field(grid, &[from]);
        // Only fixed-length discrete steps can end on the region's edge with no free step
        // further in; waypoint and velocity actions stop where the path says.
        let depth_m = match self.spec.action_mode {
            ActionMode::Discrete => APPROACH_DEPTH_M,
            _ => 0.0,
        };
        let deep_m = self.spec.task.success_distance_m - depth_m;
        let mut best: Option<(Vec2, f32)> = None;
        for (&c, &object_m) in e.goal.region.iter().zip(&e.goal.region_distance_m) {
            let Some(k) = grid.cell_at(env_grid.cell_center(c)) else {
                continue;
            };
            let d = dist.data[grid.index(k)];
            let cost = d + SHALLOW_COST * (object_m - deep_m).max(0.0);
            if d.is_finite() && best.is_none_or(|b| cost < b.1) {
                best = Some((grid.cell_center(k), cost));
            }
        }
        Ok(best.map(|b| b.0))
    }

    /// The name of the expert's planner (for reports; does not build it).
    pub fn expert_planner_name(&self) -> String {
        self.ctx.expert_planner_name()
    }
}

/// How far inside the success distance the expert aims, metres (see
/// [`NavEnv::expert_goal_cell`]).
const APPROACH_DEPTH_M: f32 = 0.15;

/// Metres of path the expert gives for each metre its goal cell lies short of
/// [`APPROACH_DEPTH_M`] inside the success distance.
const SHALLOW_COST: f32 = 2.0;

/// How far the expert's path goes on past the goal region's nearest point, metres: success
/// is judged by the distance to the object from the robot's exact position, so the cell centre
/// the path ends at can leave the robot a few centimetres short, and a discrete step aimed at an
/// end closer than a step overshoots it in whatever direction the robot faces.
const GOAL_EXTENSION_M: f32 = 0.3;

/// Appends to `path` a point up to `length_m` further along its last segment, as far as that
/// extension crosses only free cells of `grid` (in thirds of `length_m`; none when no part
/// is free).
fn extend_into_goal(grid: &crate::grid::OccupancyGrid, path: &mut PlannedPath, length_m: f32) {
    let n = path.waypoints.len();
    if n < 2 {
        return;
    }
    let (a, b) = (path.waypoints[n - 2], path.waypoints[n - 1]);
    let d = b - a;
    let len = d.length();
    if len.is_nan() || len <= 1e-6 {
        return;
    }
    for k in (1..=3).rev() {
        let end = b + d * (length_m * k as f32 / 3.0 / len);
        if crate::grid::segment_is_free(grid, b, end) {
            path.waypoints.push(end);
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Grid2;

    #[test]
    fn the_expert_path_goes_on_into_the_goal_as_far_as_the_grid_is_free() {
        // 0.1 m cells; column x = 1.2 m blocked.
        let mut g = Grid2::filled(Vec2::ZERO, 0.1, 20, 10, false);
        for y in 0..10 {
            *g.get_mut((12, y)).unwrap() = true;
        }
        let path = |end_x: f32| PlannedPath {
            waypoints: vec![Vec2::new(0.05, 0.55), Vec2::new(end_x, 0.55)],
            goal: Vec2::new(end_x, 0.55),
        };
        // Free ahead: the full 0.3 m.
        let mut p = path(0.45);
        extend_into_goal(&g, &mut p, 0.3);
        assert_eq!(p.waypoints.len(), 3);
        assert!((p.waypoints[2] - Vec2::new(0.75, 0.55)).length() < 1e-5);
        // The blocked column (from 1.2 m) 0.25 m ahead: the longest free third (0.2 m).
        let mut p = path(0.95);
        extend_into_goal(&g, &mut p, 0.3);
        assert!(
            (p.waypoints[2] - Vec2::new(1.15, 0.55)).length() < 1e-5,
            "{p:?}"
        );
        // Right before it: no extension.
        let mut p = path(1.15);
        extend_into_goal(&g, &mut p, 0.3);
        assert_eq!(p.waypoints.len(), 2);
    }
}
