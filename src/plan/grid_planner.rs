//! The paper's grid planner: an occupancy grid read from the field's fine [`Traversability`]
//! (SDF at every height the robot occupies, and what the scan observed), A*, line-of-sight
//! smoothing; text goals go to the reachable cell nearest to where the similarity peaks near
//! surfaces.

use serde::{Deserialize, Serialize};

use std::sync::Arc;

use crate::grid::{
    Grid2, OccupancyGrid, astar_weighted, reachable_from, segment_is_free, taut_points,
};
use crate::math::{Vec2, Vec3};

use super::error::PlanError;
use super::field::SceneField;
use super::grid_search::{free_cell, search};
use super::planner::{Goal, PlannedPath, Planner};
use super::traversability::{Footprint, Traversability, TraversabilityConfig};

/// Rounds of corner cutting in [`GridPlanner::smoothed`] (each halves what is left to cut).
pub(crate) const TAUT_ROUNDS: usize = 4;

/// Grid planner settings. Defaults in brackets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GridPlannerConfig {
    /// Cell size, metres [0.1; the paper uses 10-40 cm].
    pub cell_m: f32,
    /// Robot radius, metres [0.28].
    pub robot_radius_m: f32,
    /// Extra clearance added to the radius, metres [0.05]: the robot's centre keeps
    /// `robot_radius_m + buffer_m` from every obstacle.
    pub buffer_m: f32,
    /// Heights above the floor where the SDF test needs no floor awareness (spheres of the
    /// threshold radius), and where text goals are scored on the path's end, metres [0.5, 0.8,
    /// 1.1, 1.35, up to above the robot's 1.42 m top]. Lower obstacles are seen by the
    /// floor-aware test of [`TraversabilityConfig::low_heights_m`].
    pub sample_heights_m: Vec<f32>,
    /// The fine traversability grid the planner's cells are read from.
    pub traversability: TraversabilityConfig,
    /// Shortcut the A* path by line of sight [true].
    pub smooth: bool,
    /// A start or goal in an occupied cell moves to the nearest free cell within this
    /// distance, metres [0: no snapping, such starts and goals are errors].
    pub snap_m: f32,
    /// Text goals: the goal is the reachable free cell nearest to where the similarity peaks
    /// near surfaces, among peaks with such a cell within this distance, metres [0.8].
    pub goal_reach_m: f32,
    /// ... or farther: a peak whose nearest reachable cell lies `d > goal_reach_m` away
    /// competes with its score lowered by this much per metre of `d - goal_reach_m` [0.2: a
    /// nightstand in a tight gap beside the bed still wins over a stray peak elsewhere, and
    /// the robot gets as close as it can].
    pub goal_reach_penalty_per_m: f32,
    /// Passages the buffer closes (a door barely wider than the robot, a gap between a bed and
    /// a plant): when start and goal are not connected on the planner's cells, it searches the
    /// fine traversability grid where the robot's centre keeps only `robot_radius_m +
    /// narrow_buffer_m` from obstacles, metres [Some(0.02)]; text goals reach objects behind
    /// such passages. `None` (or a value not below `buffer_m`): no such search, start and goal
    /// must connect with the full buffer.
    pub narrow_buffer_m: Option<f32>,
    /// In that search, a metre where the full buffer does not fit costs as much as this many
    /// metres of open floor [4.0; at least 1], so the path squeezes only where it must.
    pub narrow_cost: f32,
}

impl GridPlannerConfig {
    /// The robot and clearances of these settings, as the traversability grid takes them.
    pub fn footprint(&self) -> Footprint<'_> {
        Footprint {
            robot_radius_m: self.robot_radius_m,
            buffer_m: self.buffer_m,
            narrow_buffer_m: self.narrow_buffer_m,
            sample_heights_m: &self.sample_heights_m,
            traversability: &self.traversability,
        }
    }
}

impl Default for GridPlannerConfig {
    fn default() -> Self {
        Self {
            cell_m: 0.1,
            robot_radius_m: 0.28,
            buffer_m: 0.05,
            sample_heights_m: vec![0.5, 0.8, 1.1, 1.35],
            traversability: TraversabilityConfig::default(),
            smooth: true,
            snap_m: 0.0,
            goal_reach_m: 0.8,
            goal_reach_penalty_per_m: 0.2,
            narrow_buffer_m: Some(0.02),
            narrow_cost: 4.0,
        }
    }
}

/// A grid planner over a [`SceneField`].
pub struct GridPlanner<'a, F: SceneField> {
    field: &'a F,
    traversability: Arc<Traversability>,
    grid: OccupancyGrid,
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
    /// floor at `floor_z` (its fine [`Traversability`] first).
    ///
    /// # Errors
    /// [`PlanError::Invalid`] for a non-positive cell size or radius, or a bad field.
    pub fn new(
        field: &'a F,
        lo: Vec2,
        hi: Vec2,
        floor_z: f32,
        config: GridPlannerConfig,
    ) -> Result<Self, PlanError> {
        validate(&config)?;
        let traversability = Traversability::new(field, lo, hi, floor_z, &config.footprint())?;
        Self::with_traversability(field, Arc::new(traversability), lo, hi, config)
    }

    /// A planner on an already built [`Traversability`] of `field` (built with this config's
    /// radius, buffer and heights), so that planners of several cell sizes share it.
    ///
    /// # Errors
    /// [`PlanError::Invalid`] for a bad config.
    pub fn with_traversability(
        field: &'a F,
        traversability: Arc<Traversability>,
        lo: Vec2,
        hi: Vec2,
        config: GridPlannerConfig,
    ) -> Result<Self, PlanError> {
        validate(&config)?;
        let mut grid = OccupancyGrid::covering(lo, hi, config.cell_m, false);
        // A planner cell is occupied when the robot's centre anywhere within half a cell of
        // its centre touches something (every fine cell there): the discs of two neighbours
        // cover the segment between their centres, so 8-connected moves (diagonals need both
        // side cells free) stay on free fine cells.
        let fine = traversability.grid();
        let r = 0.5 * config.cell_m;
        let reach = (r / fine.cell_m).ceil() as i64 + 1;
        for i in 0..grid.data.len() {
            let c = grid.cell_center(grid.cell_of_index(i));
            let mut occupied = traversability.blocked_at(c);
            if let (false, Some((fx, fy))) = (occupied, fine.cell_at(c)) {
                'disc: for dy in -reach..=reach {
                    for dx in -reach..=reach {
                        let (x, y) = (fx as i64 + dx, fy as i64 + dy);
                        if x < 0 || y < 0 {
                            continue;
                        }
                        let cell = (x as usize, y as usize);
                        if (fine.cell_center(cell) - c).length() <= r && !fine.is_free(cell) {
                            occupied = true;
                            break 'disc;
                        }
                    }
                }
            }
            grid.data[i] = occupied;
        }
        Ok(Self {
            field,
            traversability,
            grid,
            config,
        })
    }

    /// The occupancy grid it plans on.
    pub fn grid(&self) -> &OccupancyGrid {
        &self.grid
    }

    /// `path` shortcut by line of sight on the fine traversability grid and pulled taut there
    /// ([`taut_points`]): a shortcut or corner cut is taken only when its whole segment crosses
    /// free fine cells, so smoothing never cuts a corner the fine grid sees (the coarse cells
    /// alone would allow more). Pulling taut shortens Table I paths by 0.5-1 % over
    /// shortcutting alone (the cell-centre corners keep half a cell off each obstacle).
    pub fn smoothed(&self, path: &PlannedPath) -> PlannedPath {
        PlannedPath {
            waypoints: taut_points(self.traversability.grid(), &path.waypoints, TAUT_ROUNDS),
            goal: path.goal,
        }
    }

    /// `path` with `target` appended when the search snapped the goal to another cell's
    /// centre (a coarse cell that the fine grid does not call wholly free) although the fine
    /// grid calls `target` free and the segment to it clear: a 40 cm grid then ends where it
    /// was asked to, like a 10 cm one, instead of up to half a cell short.
    fn reach_snapped_goal(&self, mut path: PlannedPath, target: Vec2) -> PlannedPath {
        let fine = self.traversability.grid();
        let reachable = path.goal != target
            && fine.cell_at(target).is_some_and(|c| fine.is_free(c))
            && segment_is_free(fine, path.goal, target);
        if reachable {
            path.waypoints.push(target);
            path.goal = target;
        }
        path
    }

    /// The fine traversability grid its cells were read from.
    pub fn traversability(&self) -> &Arc<Traversability> {
        &self.traversability
    }

    /// The path from `start` to `goal` on the fine narrow grid
    /// ([`Traversability::narrow_grid`]), fine cells where the full buffer does not fit
    /// costing [`GridPlannerConfig::narrow_cost`] times their length; `None` without a narrow
    /// grid, when start or goal is not free there (within `snap_m`), or when the two do not
    /// connect there either. It does not fail: the caller reports the search on the cells.
    fn narrow_path(&self, start: Vec2, goal: Vec2) -> Result<Option<PlannedPath>, PlanError> {
        let Some(narrow) = self.traversability.narrow_grid() else {
            return Ok(None);
        };
        let (Ok(s), Ok(g)) = (
            free_cell(narrow, start, true, self.config.snap_m),
            free_cell(narrow, goal, false, self.config.snap_m),
        ) else {
            return Ok(None);
        };
        let buffered = self.traversability.grid();
        let weights: Vec<f32> = buffered
            .data
            .iter()
            .map(|&b| if b { self.config.narrow_cost } else { 1.0 })
            .collect();
        let Some(cells) = astar_weighted(narrow, &weights, s, g) else {
            return Ok(None);
        };
        let end = if narrow.cell_at(goal) == Some(g) {
            goal
        } else {
            narrow.cell_center(g)
        };
        let mut waypoints: Vec<Vec2> = cells.iter().map(|&c| narrow.cell_center(c)).collect();
        if let Some(first) = waypoints.first_mut() {
            *first = start;
        }
        if let Some(last) = waypoints.last_mut() {
            *last = end;
        }
        if waypoints.len() == 1 {
            waypoints.push(end);
        }
        // Fine-cell steps: smoothing (on the buffered grid) straightens them where the full
        // buffer fits and keeps them in the passage.
        Ok(Some(PlannedPath {
            waypoints,
            goal: end,
        }))
    }

    /// Per planner cell, whether a path from `start` reaches it: on the planner's cells, and,
    /// `through_narrow` with a narrow grid, also through passages only it opens (a free
    /// planner cell whose centre's fine cell the narrow grid connects to the start).
    ///
    /// # Errors
    /// The start's errors on the planner's cells when neither grid has it free.
    fn reachable_cells(&self, start: Vec2, through_narrow: bool) -> Result<Vec<bool>, PlanError> {
        let on_cells = free_cell(&self.grid, start, true, self.config.snap_m)
            .map(|s| reachable_from(&self.grid, s).data);
        let Some(narrow) = self.traversability.narrow_grid().filter(|_| through_narrow) else {
            return on_cells;
        };
        let Ok(s) = free_cell(narrow, start, true, self.config.snap_m) else {
            return on_cells;
        };
        let fine = reachable_from(narrow, s);
        let mut reach = on_cells.unwrap_or_else(|_| vec![false; self.grid.data.len()]);
        for (i, r) in reach.iter_mut().enumerate() {
            if !*r && !self.grid.data[i] {
                let c = self.grid.cell_center(self.grid.cell_of_index(i));
                *r = fine.cell_at(c).is_some_and(|f| fine.data[fine.index(f)]);
            }
        }
        Ok(reach)
    }

    /// The goal of a text query from `start`: where the field's similarity to `query` peaks
    /// near surfaces (the best sample of each column; a column's peak score is the mean of
    /// the two best columns within 0.15 m, rounded to whole columns), the reachable free cell
    /// nearest to the best peak, as a floor point; a peak whose nearest reachable cell lies beyond `goal_reach_m` counts `goal_reach_penalty_per_m`
    /// lower per metre beyond. Without surface samples (an empty field), the
    /// reachable cell of highest similarity over the sample heights.
    ///
    /// # Errors
    /// Start errors, or [`PlanError::UnknownQuery`] from the field.
    pub fn query_goal(&self, start: Vec2, query: &str) -> Result<Vec2, PlanError> {
        let samples = self.traversability.surface_samples();
        let centres_of = |reach: &[bool]| -> Vec<Vec2> {
            (0..reach.len())
                .filter(|&i| reach[i])
                .map(|i| self.grid.cell_center(self.grid.cell_of_index(i)))
                .collect()
        };
        // On the planner's cells first; through passages only the narrow grid opens when the
        // best peak is out of reach there and the narrow grid does better.
        let on_cells = self.reachable_cells(start, false);
        let mut best = match &on_cells {
            Ok(reach) => self.surface_goal(&centres_of(reach), samples, query)?,
            Err(_) => None,
        };
        let narrow = self.traversability.narrow_grid().is_some();
        let mut centres = match &on_cells {
            Ok(reach) => centres_of(reach),
            Err(_) => Vec::new(),
        };
        if narrow && best.is_none_or(|b| !b.within_reach) {
            let reach = self.reachable_cells(start, true)?;
            centres = centres_of(&reach);
            if let Some(g) = self.surface_goal(&centres, samples, query)?
                && best.is_none_or(|b| g.value > b.value)
            {
                best = Some(g);
            }
        } else {
            on_cells?;
        }
        if let Some(goal) = best {
            return Ok(goal.goal);
        }
        let floor_z = self.traversability.floor_z();
        let heights = &self.config.sample_heights_m;
        let points: Vec<Vec3> = centres
            .iter()
            .flat_map(|c| {
                heights
                    .iter()
                    .map(move |h| Vec3::new(c.x, c.y, floor_z + h))
            })
            .collect();
        let sim = self.field.similarity(&points, query)?;
        let per = heights.len().max(1);
        let best = (0..centres.len())
            .map(|k| {
                (
                    k,
                    sim[k * per..(k + 1) * per]
                        .iter()
                        .cloned()
                        .fold(f32::NEG_INFINITY, f32::max),
                )
            })
            .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)));
        match best {
            Some((k, _)) => Ok(centres[k]),
            None => Err(PlanError::StartOccupied(start)),
        }
    }

    /// The goal from the similarity peaks near surfaces (see [`Self::query_goal`]); `None`
    /// when there are no samples or no reachable cell.
    fn surface_goal(
        &self,
        centres: &[Vec2],
        samples: &[Vec3],
        query: &str,
    ) -> Result<Option<SurfaceGoal>, PlanError> {
        if samples.is_empty() || centres.is_empty() {
            return Ok(None);
        }
        let sim = self.traversability.surface_scores(self.field, query)?;
        // Best sample per column (columns on a 2-D grid of the samples' spacing).
        let spacing = 2.0 * self.traversability.grid().cell_m;
        let (lo, hi) = samples.iter().fold(
            (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(p.truncate()), hi.max(p.truncate())),
        );
        let mut columns: Grid2<f32> = Grid2::covering(
            lo - Vec2::splat(0.5 * spacing),
            hi + Vec2::splat(0.5 * spacing),
            spacing,
            f32::NEG_INFINITY,
        );
        for (p, v) in samples.iter().zip(sim.iter()) {
            if let Some(c) = columns.cell_at(p.truncate()) {
                let i = columns.index(c);
                columns.data[i] = columns.data[i].max(*v);
            }
        }
        // Peaks: each column scored by the mean of the two best columns within 0.15 m of it,
        // so a single stray sample does not win, while a small object (a bicycle's thin
        // frame, a nightstand beside the bed) with two neighbouring samples still does: an
        // average over the whole window lets its low neighbours (floor, wall) drown it.
        let r = (0.15 / spacing).round() as i64;
        let (w, h) = (columns.width as i64, columns.height as i64);
        let mut peaks: Vec<(f32, usize)> = Vec::new();
        for (i, &v) in columns.data.iter().enumerate() {
            if !v.is_finite() {
                continue;
            }
            let (x, y) = ((i % columns.width) as i64, (i / columns.width) as i64);
            let (mut best, mut second) = (f32::NEG_INFINITY, f32::NEG_INFINITY);
            for dy in -r..=r {
                for dx in -r..=r {
                    let (cx, cy) = (x + dx, y + dy);
                    if cx >= 0 && cy >= 0 && cx < w && cy < h {
                        let u = columns.data[(cy * w + cx) as usize];
                        if u > best {
                            second = best;
                            best = u;
                        } else if u > second {
                            second = u;
                        }
                    }
                }
            }
            // The column's own score is finite, so `best` is; `second` is not when it has
            // no scored neighbour: it counts as its own second.
            let second = if second.is_finite() { second } else { best };
            peaks.push((0.5 * (best + second), i));
        }
        peaks.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        let mut best: Option<SurfaceGoal> = None;
        for &(score, i) in peaks.iter().take(64) {
            let peak = columns.cell_center(columns.cell_of_index(i));
            let nearest = centres
                .iter()
                .enumerate()
                .map(|(k, c)| ((*c - peak).length(), k))
                .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            if let Some((d, k)) = nearest {
                let beyond = (d - self.config.goal_reach_m).max(0.0);
                let value = score - self.config.goal_reach_penalty_per_m * beyond;
                if best.is_none_or(|b| value > b.value) {
                    best = Some(SurfaceGoal {
                        value,
                        goal: centres[k],
                        within_reach: beyond == 0.0,
                    });
                }
            }
        }
        Ok(best)
    }
}

/// A text goal from the surface peaks: its score (the peak's, less the reach penalty), the
/// cell, and whether the peak lies within `goal_reach_m` of it.
#[derive(Clone, Copy, Debug)]
struct SurfaceGoal {
    value: f32,
    goal: Vec2,
    within_reach: bool,
}

/// Checks a grid planner config.
fn validate(config: &GridPlannerConfig) -> Result<(), PlanError> {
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
        && config.snap_m >= 0.0
        && config.goal_reach_m.is_finite()
        && config.goal_reach_m >= 0.0
        && config.goal_reach_penalty_per_m.is_finite()
        && config.goal_reach_penalty_per_m >= 0.0)
    {
        return Err(PlanError::Invalid(
            "robot_radius_m, buffer_m, snap_m, goal_reach_m and goal_reach_penalty_per_m must \
             be finite (snap_m, goal_reach_m, goal_reach_penalty_per_m >= 0)"
                .into(),
        ));
    }
    if config
        .narrow_buffer_m
        .is_some_and(|b| !(b.is_finite() && b >= 0.0))
    {
        return Err(PlanError::Invalid(format!(
            "narrow_buffer_m must be a finite clearance >= 0, found {:?}",
            config.narrow_buffer_m
        )));
    }
    if !(config.narrow_cost.is_finite() && config.narrow_cost >= 1.0) {
        return Err(PlanError::Invalid(format!(
            "narrow_cost must be finite and at least 1, found {}",
            config.narrow_cost
        )));
    }
    if config.sample_heights_m.iter().any(|h| !h.is_finite()) {
        return Err(PlanError::Invalid(
            "sample_heights_m must be finite heights".into(),
        ));
    }
    Ok(())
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
        let path = match search(&self.grid, start, target, false, self.config.snap_m) {
            Ok(path) => path,
            Err(
                e @ (PlanError::Unreachable { .. }
                | PlanError::StartOccupied(_)
                | PlanError::GoalOccupied(_)),
            ) => match self.narrow_path(start, target)? {
                Some(path) => path,
                None => return Err(e),
            },
            Err(e) => return Err(e),
        };
        let path = self.reach_snapped_goal(path, target);
        Ok(if self.config.smooth {
            self.smoothed(&path)
        } else {
            path
        })
    }
}
