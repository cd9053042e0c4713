//! The paper's grid planner: an occupancy grid from the map's SDF, A*, line-of-sight
//! smoothing; text goals go to the reachable cell of highest similarity.

use serde::{Deserialize, Serialize};

use crate::grid::{OccupancyGrid, reachable_from};
use crate::math::{Vec2, Vec3};

use super::error::PlanError;
use super::field::SceneField;
use super::grid_search::{free_cell, search};
use super::planner::{Goal, PlannedPath, Planner};

/// Grid planner settings. Defaults in brackets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GridPlannerConfig {
    /// Cell size, metres [0.1; the paper uses 10-40 cm].
    pub cell_m: f32,
    /// Robot radius, metres [0.28].
    pub robot_radius_m: f32,
    /// Extra clearance added to the radius, metres [0.05]: a cell is occupied when the SDF at
    /// any sample point is below `robot_radius_m + buffer_m`.
    pub buffer_m: f32,
    /// Heights above the floor at which the SDF is sampled (over the cell's centre and four
    /// corners), metres [0.5, 0.8, 1.1, 1.35: spheres of the threshold radius (0.33 m) cover
    /// the robot's body from 0.17 m to above its 1.4 m top]. The lowest sphere stays 0.17 m
    /// clear of the floor on purpose: a learned map's floor distance is off by several
    /// centimetres, and with the lowest sample at 0.35 m (2 cm of margin) the floor alone
    /// marked most free cells of a trained map occupied (navigable IoU 0.34 against 0.86 on the
    /// same map). Obstacles lower than ~0.17 m are not seen by this test; the evaluation's
    /// rapier sweep still counts any collision with them.
    pub sample_heights_m: Vec<f32>,
    /// Shortcut the A* path by line of sight [true].
    pub smooth: bool,
    /// A start or goal in an occupied cell moves to the nearest free cell within this
    /// distance, metres [0: no snapping, such starts and goals are errors].
    pub snap_m: f32,
}

impl Default for GridPlannerConfig {
    fn default() -> Self {
        Self {
            cell_m: 0.1,
            robot_radius_m: 0.28,
            buffer_m: 0.05,
            sample_heights_m: vec![0.5, 0.8, 1.1, 1.35],
            smooth: true,
            snap_m: 0.0,
        }
    }
}

/// A grid planner over a [`SceneField`].
pub struct GridPlanner<'a, F: SceneField> {
    field: &'a F,
    grid: OccupancyGrid,
    floor_z: f32,
    config: GridPlannerConfig,
}

impl<F: SceneField> std::fmt::Debug for GridPlanner<'_, F> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GridPlanner")
            .field("cells", &(self.grid.width, self.grid.height))
            .field("config", &self.config)
            .finish()
    }
}

impl<'a, F: SceneField> GridPlanner<'a, F> {
    /// Builds the occupancy grid of `field` over the floor rectangle `lo..hi` (metres) for a
    /// floor at `floor_z`.
    ///
    /// # Errors
    /// [`PlanError::Invalid`] for a non-positive cell size or radius.
    pub fn new(
        field: &'a F,
        lo: Vec2,
        hi: Vec2,
        floor_z: f32,
        config: GridPlannerConfig,
    ) -> Result<Self, PlanError> {
        if !(config.cell_m.is_finite() && config.cell_m > 0.0) {
            return Err(PlanError::Invalid(format!(
                "cell_m must be positive, found {}",
                config.cell_m
            )));
        }
        if !(config.robot_radius_m.is_finite()
            && config.robot_radius_m >= 0.0
            && config.buffer_m.is_finite()
            && config.snap_m.is_finite()
            && config.snap_m >= 0.0)
        {
            return Err(PlanError::Invalid(
                "robot_radius_m, buffer_m and snap_m must be finite (snap_m >= 0)".into(),
            ));
        }
        let mut grid = OccupancyGrid::covering(lo, hi, config.cell_m, false);
        let half = 0.5 * config.cell_m;
        let offsets = [
            Vec2::ZERO,
            Vec2::new(-half, -half),
            Vec2::new(half, -half),
            Vec2::new(-half, half),
            Vec2::new(half, half),
        ];
        let per_cell = offsets.len() * config.sample_heights_m.len();
        let mut points = Vec::with_capacity(grid.data.len() * per_cell);
        for i in 0..grid.data.len() {
            let c = grid.cell_center(grid.cell_of_index(i));
            for h in &config.sample_heights_m {
                for o in &offsets {
                    points.push(Vec3::new(c.x + o.x, c.y + o.y, floor_z + h));
                }
            }
        }
        let sdf = field.sdf(&points);
        let threshold = config.robot_radius_m + config.buffer_m;
        for (i, occupied) in grid.data.iter_mut().enumerate() {
            *occupied = sdf[i * per_cell..(i + 1) * per_cell]
                .iter()
                .any(|&d| d < threshold);
        }
        Ok(Self {
            field,
            grid,
            floor_z,
            config,
        })
    }

    /// The occupancy grid it plans on.
    pub fn grid(&self) -> &OccupancyGrid {
        &self.grid
    }

    /// The reachable free cell (from `start`) of highest similarity to `query`, as a floor
    /// point; similarity is the best over the sample heights above the cell centre.
    ///
    /// # Errors
    /// Start errors, or [`PlanError::UnknownQuery`] from the field.
    pub fn query_goal(&self, start: Vec2, query: &str) -> Result<Vec2, PlanError> {
        let s = free_cell(&self.grid, start, true, self.config.snap_m)?;
        let reach = reachable_from(&self.grid, s);
        let cells: Vec<usize> = (0..reach.data.len()).filter(|&i| reach.data[i]).collect();
        let heights = &self.config.sample_heights_m;
        let points: Vec<Vec3> = cells
            .iter()
            .flat_map(|&i| {
                let c = self.grid.cell_center(self.grid.cell_of_index(i));
                heights
                    .iter()
                    .map(move |h| Vec3::new(c.x, c.y, self.floor_z + h))
            })
            .collect();
        let sim = self.field.similarity(&points, query)?;
        let per = heights.len().max(1);
        let best = cells
            .iter()
            .enumerate()
            .map(|(k, &i)| {
                (
                    i,
                    sim[k * per..(k + 1) * per]
                        .iter()
                        .cloned()
                        .fold(f32::NEG_INFINITY, f32::max),
                )
            })
            .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)));
        match best {
            Some((i, _)) => Ok(self.grid.cell_center(self.grid.cell_of_index(i))),
            None => Err(PlanError::StartOccupied(start)),
        }
    }
}

impl<F: SceneField> Planner for GridPlanner<'_, F> {
    fn name(&self) -> String {
        format!("grid {:.0} cm", self.config.cell_m * 100.0)
    }

    fn plan(&self, start: Vec2, goal: &Goal) -> Result<PlannedPath, PlanError> {
        let target = match goal {
            Goal::Point(g) => *g,
            Goal::Query(q) => self.query_goal(start, q)?,
        };
        search(
            &self.grid,
            start,
            target,
            self.config.smooth,
            self.config.snap_m,
        )
    }
}
