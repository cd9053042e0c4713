//! The paper's gradient planner (Algorithm 2, equations 6-9): waypoints initialised from the
//! 10 cm grid path (every cell a waypoint) and optimised with Adam on
//! `lambda_o L_o + lambda_n L_n + lambda_s L_s + lambda_d L_d` through burn autodiff; the field's
//! values enter the graph with their gradients w.r.t. the points
//! (`value + (w - w.detach()) . grad`), so any [`DifferentiableField`] works.

use burn::tensor::{Device, Tensor, TensorData};
use serde::{Deserialize, Serialize};

use crate::math::{Vec2, Vec3};

use super::differentiable::DifferentiableField;
use super::error::PlanError;
use super::grid_planner::{GridPlanner, GridPlannerConfig};
use super::planner::{Goal, PlannedPath, Planner};

/// Gradient planner settings. Defaults in brackets (the paper's where it gives them).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GradientPlannerConfig {
    /// Adam learning rate, metres per step [1e-2].
    pub learning_rate: f32,
    /// Most optimisation steps [1000].
    pub max_steps: usize,
    /// Early stop: stop when the loss has not improved by more than `tolerance` (relative)
    /// for `patience` steps [50].
    pub patience: usize,
    /// Relative improvement that counts, see `patience` [1e-4].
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
    /// Keep waypoints out of collision: a step that moves a waypoint to where the field's SDF
    /// (least over the heights) is below `robot_radius_m + clearance_m` is undone for that
    /// waypoint, and its Adam moments reset [true]. Off gives the paper's plain Adam.
    pub revert_colliding_waypoints: bool,
    /// Clearance the revert rule keeps beyond the radius, metres [0.05, the grid planner's
    /// buffer: the sample heights miss low obstacle edges, and the robot moves between
    /// waypoints; 0.03 gave 2-4 % colliding paths on the shipped scenes].
    pub clearance_m: f32,
    /// Cell size of the grid planner that gives the initial path, metres [0.1].
    pub init_cell_m: f32,
    /// Snapping of the initial grid planner ([`GridPlannerConfig::snap_m`]), metres [0].
    pub snap_m: f32,
    /// Let the length loss move a free (query) goal [false]: with the paper's weights the
    /// length term (25) outpulls the semantic term (15) on the last waypoint and drags the goal
    /// back along the path, so by default `L_d` sees the last waypoint detached and only
    /// `L_s`, `L_o` and `L_n` move it.
    pub length_moves_goal: bool,
}

impl Default for GradientPlannerConfig {
    fn default() -> Self {
        let grid = GridPlannerConfig::default();
        Self {
            learning_rate: 1e-2,
            max_steps: 1000,
            patience: 50,
            tolerance: 1e-4,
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
            snap_m: 0.0,
            length_moves_goal: false,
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

/// A gradient plan with its optimisation trace.
#[derive(Clone, Debug, PartialEq)]
pub struct GradientPlan {
    /// The optimised path.
    pub path: PlannedPath,
    /// The initial path (the grid planner's, every cell a waypoint).
    pub initial: PlannedPath,
    /// The loss before each step, then after the last.
    pub losses: Vec<GradientLoss>,
    /// Steps taken.
    pub steps: usize,
    /// Waypoint moves undone because they ran into an obstacle.
    pub reverted_moves: usize,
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
    /// # Errors
    /// The initial planner's errors, or field failures.
    pub fn plan_with_trace(&self, start: Vec2, goal: &Goal) -> Result<GradientPlan, PlanError> {
        let initial = self.init.plan(start, goal)?;
        let fixed_end = matches!(goal, Goal::Point(_));
        let query = match goal {
            Goal::Query(q) => Some(q.as_str()),
            Goal::Point(_) => None,
        };
        self.optimise(initial, fixed_end, query)
    }

    /// Optimises `initial` (its first waypoint stays fixed; its last too when `fixed_end`),
    /// pulling the last waypoint towards `query` when given.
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
        let free_end = if fixed_end { n - 1 } else { n };
        let free: Vec<usize> = (1..free_end).collect();
        let mut points: Vec<Vec2> = initial.waypoints.clone();
        let mut losses = Vec::new();
        if free.is_empty() {
            losses.push(self.loss_only(&points, query)?);
            return Ok(GradientPlan {
                path: initial.clone(),
                initial,
                losses,
                steps: 0,
                reverted_moves: 0,
            });
        }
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
        loop {
            let (loss, grad, clear) = self.evaluate(&points, &free, query)?;
            losses.push(loss);
            // A candidate result: every free waypoint clear, or still where it started.
            let candidate = free
                .iter()
                .enumerate()
                .all(|(k, &i)| clear[k] || points[i] == initial.waypoints[i]);
            if candidate && loss.total < best.0 - self.config.tolerance * best.0.abs().max(1e-6) {
                best = (loss.total, points.clone());
                since_best = 0;
            } else {
                since_best += 1;
            }
            // Undo moves into collision.
            let mut frozen = vec![false; free.len()];
            if self.config.revert_colliding_waypoints {
                for (k, &i) in free.iter().enumerate() {
                    if clear[k] {
                        safe[i] = points[i];
                    } else if points[i] != safe[i] {
                        points[i] = safe[i];
                        adam.m[2 * k..2 * k + 2].fill(0.0);
                        adam.v[2 * k..2 * k + 2].fill(0.0);
                        frozen[k] = true;
                        reverted_moves += 1;
                    }
                }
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
            steps += 1;
        }
        // The best collision-checked state (the state where the loss was lowest among those
        // whose waypoints were all clear or reverted to clear positions).
        let waypoints = if best.0.is_finite() { best.1 } else { points };
        let goal = waypoints.last().copied().unwrap_or(initial.goal);
        Ok(GradientPlan {
            path: PlannedPath { waypoints, goal },
            initial,
            losses,
            steps,
            reverted_moves,
        })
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
