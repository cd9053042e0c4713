//! The paper's gradient planner (Algorithm 2, equations 6-9): waypoints initialised from the
//! 10 cm grid path (every cell a waypoint) and optimised with Adam on
//! `lambda_o L_o + lambda_n L_n + lambda_s L_s + lambda_d L_d` through burn autodiff; the field's
//! values enter the graph with their gradients w.r.t. the points
//! (`value + (w - w.detach()) . grad`), so any [`DifferentiableField`] works.
//!
//! It never makes the grid path worse: a step that would move a waypoint into the field's
//! obstacle margin, or make a segment next to it cross an occupied cell of the initial grid
//! ([`segment_is_free`]), is refused for that waypoint; the result is checked segment by
//! segment (falling back to the initial path), shortcut by line of sight on the same grid,
//! and for point goals replaced by the smoothed grid path when that is shorter.

use burn::tensor::{Device, Tensor, TensorData};
use serde::{Deserialize, Serialize};

use crate::grid::{OccupancyGrid, reachable_from, segment_is_free, shortcut_points, taut_points};
use crate::math::{Vec2, Vec3};

use super::differentiable::DifferentiableField;
use super::error::PlanError;
use super::grid_planner::{GridPlanner, GridPlannerConfig, TAUT_ROUNDS};
use super::grid_search::free_cell;
use super::planner::{Goal, PlannedPath, Planner};

/// Gradient planner settings. Defaults in brackets (the paper's where it gives them).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GradientPlannerConfig {
    /// Adam learning rate, metres per step [1e-2].
    pub learning_rate: f32,
    /// Most optimisation steps [1000].
    pub max_steps: usize,
    /// Early stop: stop when the loss of the states that pass every check has not improved
    /// by more than `tolerance` (relative) for `patience` steps [20; with 50 and a tolerance
    /// of 1e-4 plans took 2.3x the steps (up to 1.5 s on the apartment's trained map) for the
    /// same length, semantic and SPL figures on the apartment and office evaluations].
    pub patience: usize,
    /// Relative improvement that counts, see `patience` [1e-3].
    pub tolerance: f32,
    /// Weight of the obstacle loss `L_o` (eq. 6) [1].
    pub lambda_o: f32,
    /// Weight of the spacing loss `L_n` (eq. 7) [1].
    pub lambda_n: f32,
    /// Weight of the semantic loss `L_s` (eq. 8) [15].
    pub lambda_s: f32,
    /// Weight of the length loss `L_d` (eq. 9) [25].
    pub lambda_d: f32,
    /// Robot radius, metres [0.28].
    pub robot_radius_m: f32,
    /// Clearance added to the radius: `d_min = robot_radius_m + buffer_m` in `L_o` [0.05].
    pub buffer_m: f32,
    /// Heights above the floor at which the field is sampled over each waypoint, metres [as
    /// the grid planner: 0.5, 0.8, 1.1, 1.35].
    pub sample_heights_m: Vec<f32>,
    /// Keep waypoints and segments out of collision: a step that moves a waypoint to where the
    /// field's SDF (least over the heights) is below `robot_radius_m + clearance_m`, or so that
    /// a segment next to it touches an occupied cell of the initial grid, is undone for that
    /// waypoint, and its Adam moments reset [true]. Off gives the paper's plain Adam; either
    /// way the result is the lowest-loss state that passes both tests (or the initial path).
    pub revert_colliding_waypoints: bool,
    /// Clearance the revert rule keeps beyond the radius, metres [0.05, the grid planner's
    /// buffer: the sample heights miss low obstacle edges, and the robot moves between
    /// waypoints; 0.03 gave 2-4 % colliding paths on the shipped scenes].
    pub clearance_m: f32,
    /// Cell size of the grid planner that gives the initial path, metres [0.1].
    pub init_cell_m: f32,
    /// Longest segment of the initial path after thinning, metres [0.3]: the grid path has a
    /// waypoint per cell (10-14 cm apart); waypoints are dropped while the segment that
    /// replaces them stays this short and crosses only free cells of the fine grid. Each
    /// optimisation step evaluates the network at every waypoint, so plan time falls with the
    /// count (2.5x fewer at 0.3 m; 0 keeps every cell).
    pub waypoint_spacing_m: f32,
    /// Snapping of the initial grid planner ([`GridPlannerConfig::snap_m`]), metres [0].
    pub snap_m: f32,
    /// Let the length loss move a free (query) goal [false]: with the paper's weights the
    /// length term (25) outpulls the semantic term (15) on the last waypoint and drags the goal
    /// back along the path, so by default `L_d` sees the last waypoint detached and only
    /// `L_s`, `L_o` and `L_n` move it.
    pub length_moves_goal: bool,
    /// Let the optimisation move the last waypoint of a text goal (the paper's `L_s` pull
    /// towards the similarity peak) [false]: the grid planner already ends at the reachable
    /// cell nearest the peak with its clearance, and pulling the end closer to the object
    /// lowered success and touched chairs in the true scene (office_1 map, session 6: success
    /// 0.927 -> 0.885, collision rate 0 -> 0.026, Table II semantic ratio +0.005). Off, a text
    /// goal's path keeps the grid planner's end and only its interior is optimised.
    pub query_goal_moves: bool,
}

impl Default for GradientPlannerConfig {
    fn default() -> Self {
        let grid = GridPlannerConfig::default();
        Self {
            learning_rate: 1e-2,
            max_steps: 1000,
            patience: 20,
            tolerance: 1e-3,
            lambda_o: 1.0,
            lambda_n: 1.0,
            lambda_s: 15.0,
            lambda_d: 25.0,
            robot_radius_m: grid.robot_radius_m,
            buffer_m: grid.buffer_m,
            sample_heights_m: grid.sample_heights_m,
            revert_colliding_waypoints: true,
            clearance_m: 0.05,
            init_cell_m: 0.1,
            waypoint_spacing_m: 0.3,
            snap_m: 0.0,
            length_moves_goal: false,
            query_goal_moves: false,
        }
    }
}

impl GradientPlannerConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// [`PlanError::Invalid`] naming the field.
    pub fn validate(&self) -> Result<(), PlanError> {
        let bad = |field: &str, v: f32, want: &str| {
            Err(PlanError::Invalid(format!(
                "gradient planner config `{field}` = {v}: expected {want}"
            )))
        };
        if !(self.learning_rate.is_finite() && self.learning_rate > 0.0) {
            return bad("learning_rate", self.learning_rate, "a positive number");
        }
        for (name, v) in [
            ("lambda_o", self.lambda_o),
            ("lambda_n", self.lambda_n),
            ("lambda_s", self.lambda_s),
            ("lambda_d", self.lambda_d),
            ("robot_radius_m", self.robot_radius_m),
            ("buffer_m", self.buffer_m),
            ("clearance_m", self.clearance_m),
            ("snap_m", self.snap_m),
            ("tolerance", self.tolerance),
            ("waypoint_spacing_m", self.waypoint_spacing_m),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(name, v, "a finite number >= 0");
            }
        }
        if !(self.init_cell_m.is_finite() && self.init_cell_m > 0.0) {
            return bad("init_cell_m", self.init_cell_m, "a positive number");
        }
        if self.sample_heights_m.is_empty() || self.sample_heights_m.iter().any(|h| !h.is_finite())
        {
            return Err(PlanError::Invalid(
                "gradient planner config `sample_heights_m`: expected at least one finite height"
                    .into(),
            ));
        }
        Ok(())
    }
}

/// The loss terms of one step (unweighted) and the weighted total.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct GradientLoss {
    /// Obstacle loss `L_o`.
    pub obstacle: f32,
    /// Spacing loss `L_n`.
    pub spacing: f32,
    /// Semantic loss `L_s` (0 for point goals).
    pub semantic: f32,
    /// Length loss `L_d`, metres.
    pub length: f32,
    /// The weighted sum.
    pub total: f32,
}

/// Where the path of a [`GradientPlan`] comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum PathSource {
    /// The optimised waypoints (the lowest-loss state that passed every check), shortcut by
    /// line of sight.
    Optimised,
    /// The initial path, shortcut by line of sight: nothing to optimise, or the optimised
    /// path failed the final check (the fallback).
    Initial,
    /// The line-of-sight-smoothed grid path on the same grid (point goals only), shorter than
    /// the optimised one.
    SmoothedGrid,
}

/// A gradient plan with its optimisation trace.
#[derive(Clone, Debug, PartialEq)]
pub struct GradientPlan {
    /// The optimised path: every segment between consecutive waypoints crosses only free
    /// cells of the initial grid, except a segment of the initial path kept as it was, or one
    /// of the grid planner's own from a snapped start or to a snapped goal.
    pub path: PlannedPath,
    /// The initial path (the grid planner's, every cell a waypoint).
    pub initial: PlannedPath,
    /// The loss before each step, then after the last.
    pub losses: Vec<GradientLoss>,
    /// Steps taken.
    pub steps: usize,
    /// Waypoint moves undone because they ran into an obstacle: into the field's margin, or
    /// with a neighbouring segment over an occupied cell.
    pub reverted_moves: usize,
    /// Where `path` comes from.
    pub source: PathSource,
}

/// The gradient planner over a [`DifferentiableField`].
pub struct GradientPlanner<'a, F: DifferentiableField> {
    field: &'a F,
    init: GridPlanner<'a, F>,
    floor_z: f32,
    config: GradientPlannerConfig,
    device: Device,
}

impl<F: DifferentiableField> std::fmt::Debug for GradientPlanner<'_, F> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GradientPlanner")
            .field("config", &self.config)
            .finish()
    }
}

/// Adam moments of the free waypoints.
struct Adam {
    m: Vec<f32>,
    v: Vec<f32>,
    t: i32,
}

/// The optimisation's tests on the initial planner's grid.
struct Checks<'g> {
    grid: &'g OccupancyGrid,
    /// The initial waypoints: a segment left as it was there always passes.
    initial: &'g [Vec2],
    /// Each waypoint's index among the free ones (`None`: fixed).
    slot: &'g [Option<usize>],
}

impl Checks<'_> {
    /// Whether segment `i` (`points[i] -> points[i + 1]`) passes: it crosses only free cells,
    /// or it is the initial path's segment `i`.
    fn segment_ok(&self, points: &[Vec2], i: usize) -> bool {
        let (a, b) = (points[i], points[i + 1]);
        (a == self.initial[i] && b == self.initial[i + 1]) || segment_is_free(self.grid, a, b)
    }

    /// Whether every segment passes and every free waypoint is clear (`clear`, per free
    /// waypoint) or where it started.
    fn path_passes(&self, points: &[Vec2], free: &[usize], clear: &[bool]) -> bool {
        free.iter()
            .enumerate()
            .all(|(k, &i)| clear[k] || points[i] == self.initial[i])
            && (0..points.len() - 1).all(|i| self.segment_ok(points, i))
    }

    /// Moves waypoint `i` back to `safe[i]` when it is free and moved, resetting its Adam
    /// moments and freezing it for this step; the number of moves undone (0 or 1).
    fn undo(
        &self,
        i: usize,
        points: &mut [Vec2],
        safe: &[Vec2],
        adam: &mut Adam,
        frozen: &mut [bool],
    ) -> usize {
        let Some(k) = self.slot[i] else {
            return 0;
        };
        if points[i] == safe[i] {
            return 0;
        }
        points[i] = safe[i];
        adam.m[2 * k..2 * k + 2].fill(0.0);
        adam.v[2 * k..2 * k + 2].fill(0.0);
        frozen[k] = true;
        1
    }

    /// Checks the segments `work` (indices `i` of `points[i] -> points[i + 1]`) that have a
    /// moved end (not at `safe`); a failing one has its moved ends undone, and the segments
    /// next to those are checked in turn. Returns the moves undone. Every segment passes
    /// afterwards when every segment of `safe`, and every one outside `work` with an end
    /// moved, did: work in the number of moved waypoints, not the path's length.
    fn settle(
        &self,
        mut work: Vec<usize>,
        points: &mut [Vec2],
        safe: &[Vec2],
        adam: &mut Adam,
        frozen: &mut [bool],
    ) -> usize {
        let n = points.len();
        let mut undone = 0;
        while let Some(i) = work.pop() {
            if i + 1 >= n
                || (points[i] == safe[i] && points[i + 1] == safe[i + 1])
                || self.segment_ok(points, i)
            {
                continue;
            }
            for j in [i, i + 1] {
                if self.undo(j, points, safe, adam, frozen) == 1 {
                    undone += 1;
                    if j > 0 {
                        work.push(j - 1);
                    }
                    work.push(j);
                }
            }
        }
        undone
    }
}

impl<'a, F: DifferentiableField> GradientPlanner<'a, F> {
    /// A planner on `field` over the floor rectangle `lo..hi` for a floor at `floor_z`; builds
    /// the initial grid planner (`init_cell_m`, no smoothing).
    ///
    /// # Errors
    /// [`PlanError::Invalid`] for a bad config.
    pub fn new(
        field: &'a F,
        lo: Vec2,
        hi: Vec2,
        floor_z: f32,
        config: GradientPlannerConfig,
    ) -> Result<Self, PlanError> {
        config.validate()?;
        let grid = GridPlannerConfig {
            cell_m: config.init_cell_m,
            robot_radius_m: config.robot_radius_m,
            buffer_m: config.buffer_m,
            sample_heights_m: config.sample_heights_m.clone(),
            smooth: false,
            snap_m: config.snap_m,
            ..GridPlannerConfig::default()
        };
        let init = GridPlanner::new(field, lo, hi, floor_z, grid)?;
        Ok(Self {
            field,
            init,
            floor_z,
            config,
            device: Device::flex().autodiff(),
        })
    }

    /// The planner that gives the initial path.
    pub fn initial_planner(&self) -> &GridPlanner<'a, F> {
        &self.init
    }

    /// The config.
    pub fn config(&self) -> &GradientPlannerConfig {
        &self.config
    }

    /// Plans from `start` to `goal`, returning the optimisation trace too.
    ///
    /// Never worse than the grid path it starts from: every segment of the result crosses only
    /// free cells of the initial grid (or is a segment of the initial path, for a snapped start
    /// or goal). For a point goal the result is no longer than the 10 cm grid planner's
    /// smoothed path on the same grid, which it becomes when that is shorter; for a text goal
    /// the last waypoint ends in a free cell reachable from the start.
    ///
    /// # Errors
    /// The initial planner's errors, or field failures.
    pub fn plan_with_trace(&self, start: Vec2, goal: &Goal) -> Result<GradientPlan, PlanError> {
        let cells = self.init.plan(start, goal)?;
        let grid = self.init.grid();
        match goal {
            Goal::Point(_) => {
                // The grid planner's own result (smoothed from every cell): the bound.
                let smoothed = self.init.smoothed(&cells);
                let initial = self.thinned(cells);
                let mut plan = self.optimise(initial, true, None)?;
                if smoothed.length_m() < plan.path.length_m()
                    && self.smoothed_is_feasible(&smoothed, &plan.initial)
                {
                    plan.path = smoothed;
                    plan.source = PathSource::SmoothedGrid;
                }
                Ok(plan)
            }
            Goal::Query(q) => {
                let fixed_end = !self.config.query_goal_moves;
                let mut plan = self.optimise(self.thinned(cells), fixed_end, Some(q.as_str()))?;
                let s = free_cell(grid, start, true, self.config.snap_m)?;
                let reach = reachable_from(grid, s);
                let end = plan
                    .path
                    .waypoints
                    .last()
                    .copied()
                    .unwrap_or(plan.path.goal);
                let reachable = grid
                    .cell_at(end)
                    .is_some_and(|c| reach.get(c) == Some(&true));
                if !reachable {
                    let waypoints = shortcut_points(grid, &plan.initial.waypoints);
                    plan.path = PlannedPath {
                        waypoints,
                        goal: plan.initial.goal,
                    };
                    plan.source = PathSource::Initial;
                }
                Ok(plan)
            }
        }
    }

    /// `path` with waypoints dropped while the segment that replaces them is at most
    /// `waypoint_spacing_m` long and crosses only free cells of the fine grid (so a segment
    /// from a snapped start or to a snapped goal, which no free test passes, stays as it was).
    fn thinned(&self, path: PlannedPath) -> PlannedPath {
        let spacing = self.config.waypoint_spacing_m;
        let n = path.waypoints.len();
        if n < 3 || spacing <= 0.0 {
            return path;
        }
        let grid = self.init.traversability().grid();
        let w = &path.waypoints;
        let mut out = vec![w[0]];
        for i in 1..n - 1 {
            let last = out[out.len() - 1];
            let droppable =
                (w[i + 1] - last).length() <= spacing && segment_is_free(grid, last, w[i + 1]);
            if !droppable {
                out.push(w[i]);
            }
        }
        out.push(w[n - 1]);
        PlannedPath {
            waypoints: out,
            goal: path.goal,
        }
    }

    /// Whether the smoothed grid path `smoothed` passes the segment test everywhere, its
    /// segments from a snapped start or to a snapped goal (points in occupied cells, which no
    /// segment from them can pass) excepted: those are the grid planner's own.
    fn smoothed_is_feasible(&self, smoothed: &PlannedPath, initial: &PlannedPath) -> bool {
        let grid = self.init.traversability().grid();
        let occupied =
            |p: Option<&Vec2>| p.is_some_and(|p| grid.cell_at(*p).is_none_or(|c| !grid.is_free(c)));
        let snapped_start = occupied(initial.waypoints.first());
        let snapped_end = occupied(initial.waypoints.last());
        let n = smoothed.waypoints.len();
        smoothed.waypoints.windows(2).enumerate().all(|(k, w)| {
            (k == 0 && snapped_start)
                || (k + 2 == n && snapped_end)
                || segment_is_free(grid, w[0], w[1])
        })
    }

    /// Optimises `initial` (its first waypoint stays fixed; its last too when `fixed_end`),
    /// pulling the last waypoint towards `query` when given.
    ///
    /// Moves are checked against the field (SDF at the waypoint) and against the initial
    /// planner's grid (every segment next to a moved waypoint must cross only free cells; a
    /// segment of `initial` left as it was is always accepted). The result is the lowest-loss
    /// state that passed both (checked again, segment by segment; else `initial`), shortcut
    /// by line of sight on the same grid.
    ///
    /// # Errors
    /// Field failures, or [`PlanError::Invalid`] for a path of fewer than two waypoints.
    pub fn optimise(
        &self,
        initial: PlannedPath,
        fixed_end: bool,
        query: Option<&str>,
    ) -> Result<GradientPlan, PlanError> {
        let n = initial.waypoints.len();
        if n < 2 || initial.waypoints.iter().any(|p| !p.is_finite()) {
            return Err(PlanError::Invalid(format!(
                "the initial path needs at least two finite waypoints, found {n}"
            )));
        }
        // Segments are checked on the fine traversability grid the initial grid was read from.
        let grid = self.init.traversability().grid();
        let free_end = if fixed_end { n - 1 } else { n };
        let free: Vec<usize> = (1..free_end).collect();
        // slot[i]: the index of waypoint i among the free ones.
        let mut slot = vec![None; n];
        for (k, &i) in free.iter().enumerate() {
            slot[i] = Some(k);
        }
        let mut points: Vec<Vec2> = initial.waypoints.clone();
        let mut losses = Vec::new();
        if free.is_empty() {
            losses.push(self.loss_only(&points, query)?);
            return Ok(GradientPlan {
                path: PlannedPath {
                    waypoints: shortcut_points(grid, &initial.waypoints),
                    goal: initial.goal,
                },
                initial,
                losses,
                steps: 0,
                reverted_moves: 0,
                source: PathSource::Initial,
            });
        }
        let checks = Checks {
            grid,
            initial: &initial.waypoints,
            slot: &slot,
        };
        // The last accepted position of every waypoint: a state that passes every check.
        let mut safe = points.clone();
        let mut adam = Adam {
            m: vec![0.0; 2 * free.len()],
            v: vec![0.0; 2 * free.len()],
            t: 0,
        };
        let mut best = (f32::INFINITY, points.clone());
        let mut since_best = 0usize;
        let mut reverted_moves = 0usize;
        let mut steps = 0usize;
        let revert = self.config.revert_colliding_waypoints;
        loop {
            let (loss, grad, clear) = self.evaluate(&points, &free, query)?;
            losses.push(loss);
            let mut frozen = vec![false; free.len()];
            // Whether the evaluated state passes every check (then it may be the result).
            let feasible = if revert {
                // Undo moves into the field's margin, then the neighbours' moves whose
                // segments no longer pass (the other segments passed before the evaluation).
                let mut work = Vec::new();
                let mut undone = 0usize;
                for (k, &i) in free.iter().enumerate() {
                    if !clear[k] && points[i] != safe[i] {
                        undone += checks.undo(i, &mut points, &safe, &mut adam, &mut frozen);
                        work.extend([i - 1, i]);
                    }
                }
                undone += checks.settle(work, &mut points, &safe, &mut adam, &mut frozen);
                reverted_moves += undone;
                safe.clone_from(&points);
                undone == 0
            } else {
                checks.path_passes(&points, &free, &clear)
            };
            // (The first feasible state always counts: `inf - inf` would be NaN.)
            let improves = !best.0.is_finite()
                || loss.total < best.0 - self.config.tolerance * best.0.abs().max(1e-6);
            if feasible && improves {
                best = (loss.total, points.clone());
                since_best = 0;
            } else {
                since_best += 1;
            }
            if steps >= self.config.max_steps || since_best >= self.config.patience.max(1) {
                break;
            }
            adam.t += 1;
            let (b1, b2, eps) = (0.9f32, 0.999f32, 1e-8f32);
            let c1 = 1.0 - b1.powi(adam.t);
            let c2 = 1.0 - b2.powi(adam.t);
            for (k, &i) in free.iter().enumerate() {
                if frozen[k] {
                    continue;
                }
                let mut p = [points[i].x, points[i].y];
                for (a, coord) in p.iter_mut().enumerate() {
                    let j = 2 * k + a;
                    let g = grad[j];
                    adam.m[j] = b1 * adam.m[j] + (1.0 - b1) * g;
                    adam.v[j] = b2 * adam.v[j] + (1.0 - b2) * g * g;
                    let mh = adam.m[j] / c1;
                    let vh = adam.v[j] / c2;
                    *coord -= self.config.learning_rate * mh / (vh.sqrt() + eps);
                }
                points[i] = Vec2::new(p[0], p[1]);
            }
            if revert {
                // Refuse moves whose segments would cross an occupied cell: only the segments
                // next to moved waypoints can have changed.
                let work: Vec<usize> = free
                    .iter()
                    .filter(|&&i| points[i] != safe[i])
                    .flat_map(|&i| [i - 1, i])
                    .collect();
                let mut frozen = vec![false; free.len()];
                reverted_moves += checks.settle(work, &mut points, &safe, &mut adam, &mut frozen);
            }
            steps += 1;
        }
        // The best state that passed every check; verified once more, segment by segment (and
        // the field at its moved waypoints), else the initial path.
        let (waypoints, source) =
            if best.0.is_finite() && self.passes_final_check(&checks, &best.1)? {
                (best.1, PathSource::Optimised)
            } else {
                (initial.waypoints.clone(), PathSource::Initial)
            };
        let waypoints = taut_points(grid, &waypoints, TAUT_ROUNDS);
        let goal = waypoints.last().copied().unwrap_or(initial.goal);
        Ok(GradientPlan {
            path: PlannedPath { waypoints, goal },
            initial,
            losses,
            steps,
            reverted_moves,
            source,
        })
    }

    /// Whether `points` (a state of the optimisation) passes every check: each segment (see
    /// [`Checks::segment_ok`]) and the field's clearance at every moved waypoint.
    fn passes_final_check(&self, checks: &Checks<'_>, points: &[Vec2]) -> Result<bool, PlanError> {
        if points.len() != checks.initial.len()
            || !(0..points.len() - 1).all(|i| checks.segment_ok(points, i))
        {
            return Ok(false);
        }
        let moved: Vec<Vec2> = points
            .iter()
            .zip(checks.initial)
            .filter(|(p, q)| p != q)
            .map(|(p, _)| *p)
            .collect();
        if moved.is_empty() {
            return Ok(true);
        }
        let d_min = self.config.robot_radius_m + self.config.clearance_m;
        Ok(self
            .field
            .sdf(&self.samples(&moved))?
            .iter()
            .all(|&d| d >= d_min))
    }

    /// The field samples over each of `points`: for every point, one sample per height.
    fn samples(&self, points: &[Vec2]) -> Vec<Vec3> {
        points
            .iter()
            .flat_map(|p| {
                self.config
                    .sample_heights_m
                    .iter()
                    .map(move |h| Vec3::new(p.x, p.y, self.floor_z + h))
            })
            .collect()
    }

    /// The loss of `points` without gradients (for paths with nothing to optimise).
    fn loss_only(&self, points: &[Vec2], query: Option<&str>) -> Result<GradientLoss, PlanError> {
        let all: Vec<usize> = (0..points.len()).collect();
        Ok(self.evaluate(points, &all, query)?.0)
    }

    /// Loss, its gradient w.r.t. the free waypoints (`[2 * free.len()]`, x then y), and per free
    /// waypoint whether it is clear of obstacles (least SDF over heights >= robot radius +
    /// clearance).
    fn evaluate(
        &self,
        points: &[Vec2],
        free: &[usize],
        query: Option<&str>,
    ) -> Result<(GradientLoss, Vec<f32>, Vec<bool>), PlanError> {
        let c = &self.config;
        let n = points.len();
        let m = free.len();
        let heights = c.sample_heights_m.len();
        let dev = &self.device;
        let free_points: Vec<Vec2> = free.iter().map(|&i| points[i]).collect();
        let (sdf, sdf_grad) = self.field.sdf_and_gradient(&self.samples(&free_points))?;
        let clear: Vec<bool> = (0..m)
            .map(|k| {
                sdf[k * heights..(k + 1) * heights]
                    .iter()
                    .all(|&d| d >= c.robot_radius_m + c.clearance_m)
            })
            .collect();

        let flat: Vec<f32> = free_points.iter().flat_map(|p| [p.x, p.y]).collect();
        let w = Tensor::<2>::from_data(TensorData::new(flat, [m, 2]), dev).require_grad();
        let dw = w.clone() - w.clone().detach();
        // The whole path, fixed points as constants.
        let mut rows: Vec<Tensor<2>> = Vec::new();
        let mut k = 0usize;
        let mut i = 0usize;
        while i < n {
            if k < m && free[k] == i {
                // A run of consecutive free waypoints.
                let k0 = k;
                while k < m && free[k] == i {
                    k += 1;
                    i += 1;
                }
                rows.push(w.clone().slice([k0..k, 0..2]));
            } else {
                rows.push(Tensor::<2>::from_data(
                    TensorData::new(vec![points[i].x, points[i].y], [1, 2]),
                    dev,
                ));
                i += 1;
            }
        }
        let path = Tensor::cat(rows, 0);
        let seg_lengths = |path: Tensor<2>| {
            let seg = path.clone().slice([1..n, 0..2]) - path.slice([0..n - 1, 0..2]);
            seg.square().sum_dim(1).add_scalar(1e-12).sqrt() // [n - 1, 1]
        };
        let lengths = seg_lengths(path.clone());
        let free_goal = free.last() == Some(&(n - 1));
        let loss_d = if free_goal && !c.length_moves_goal {
            // The same path with the last waypoint detached.
            let head = path.clone().slice([0..n - 1, 0..2]);
            let tail = path.slice([n - 1..n, 0..2]).detach();
            seg_lengths(Tensor::cat(vec![head, tail], 0)).sum()
        } else {
            lengths.clone().sum()
        };
        let loss_n = if n > 2 {
            (lengths.clone().slice([1..n - 1, 0..1]) - lengths.slice([0..n - 2, 0..1]))
                .abs()
                .sum()
        } else {
            Tensor::<1>::zeros([1], dev)
        };
        // L_o over every free waypoint and height: clamp(d_min - sdf, 0).
        let d_min = c.robot_radius_m + c.buffer_m;
        let mut sdf_vals = Vec::with_capacity(m * heights);
        let mut gx = Vec::with_capacity(m * heights);
        let mut gy = Vec::with_capacity(m * heights);
        for k in 0..m {
            for h in 0..heights {
                let j = k * heights + h;
                sdf_vals.push(sdf[j]);
                gx.push(sdf_grad[j].x);
                gy.push(sdf_grad[j].y);
            }
        }
        let tensor_mh = |v: Vec<f32>| Tensor::<2>::from_data(TensorData::new(v, [m, heights]), dev);
        let dx = dw.clone().slice([0..m, 0..1]); // [m, 1], broadcast over heights
        let dy = dw.clone().slice([0..m, 1..2]);
        let sdf_t = tensor_mh(sdf_vals) + dx * tensor_mh(gx) + dy * tensor_mh(gy);
        let loss_o = sdf_t.neg().add_scalar(d_min).clamp_min(0.0).sum();
        // L_s: minus the similarity of the last waypoint (mean over heights).
        let loss_s = match query {
            Some(q) if free_goal => {
                let last = *points.last().unwrap_or(&Vec2::ZERO);
                let (s, g) = self
                    .field
                    .similarity_and_gradient(&self.samples(&[last]), q)?;
                let hn = s.len().max(1) as f32;
                let value: f32 = s.iter().sum::<f32>() / hn;
                let gxy = g.iter().fold(Vec2::ZERO, |a, v| a + v.truncate()) / hn;
                let d_last = dw.slice([m - 1..m, 0..2]);
                let grad_t =
                    Tensor::<2>::from_data(TensorData::new(vec![gxy.x, gxy.y], [1, 2]), dev);
                (d_last * grad_t).sum().add_scalar(value).neg()
            }
            _ => Tensor::<1>::zeros([1], dev),
        };
        let total = loss_o.clone().mul_scalar(c.lambda_o)
            + loss_n.clone().mul_scalar(c.lambda_n)
            + loss_s.clone().mul_scalar(c.lambda_s)
            + loss_d.clone().mul_scalar(c.lambda_d);
        let scalar = |t: Tensor<1>| -> Result<f32, PlanError> {
            t.into_data()
                .try_into_vec_as::<f32>()
                .map_err(|e| PlanError::Invalid(format!("reading a loss back: {e:?}")))?
                .first()
                .copied()
                .ok_or_else(|| PlanError::Invalid("empty loss".into()))
        };
        let loss = GradientLoss {
            obstacle: scalar(loss_o)?,
            spacing: scalar(loss_n)?,
            semantic: scalar(loss_s)?,
            length: scalar(loss_d)?,
            total: scalar(total.clone())?,
        };
        let grads = total.backward();
        let grad = match w.grad(&grads) {
            Some(g) => g
                .into_data()
                .try_into_vec_as::<f32>()
                .map_err(|e| PlanError::Invalid(format!("reading a gradient back: {e:?}")))?,
            None => vec![0.0; 2 * m],
        };
        if !grad.iter().all(|g| g.is_finite()) || !loss.total.is_finite() {
            return Err(PlanError::Invalid(format!(
                "the loss or its gradient is not finite ({loss:?})"
            )));
        }
        Ok((loss, grad, clear))
    }
}

impl<F: DifferentiableField> Planner for GradientPlanner<'_, F> {
    fn name(&self) -> String {
        "gradient".into()
    }

    fn plan(&self, start: Vec2, goal: &Goal) -> Result<PlannedPath, PlanError> {
        Ok(self.plan_with_trace(start, goal)?.path)
    }
}
