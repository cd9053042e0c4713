//! [`Traversability`]: where the robot's centre may stand, on a fine grid over the floor, from
//! a [`SceneField`]'s signed distance at every height the robot occupies and, for a learned
//! map, from what its training scan observed ([`ObservedSpace`]).
//!
//! The SDF test sees obstacles from just above the floor to the robot's top without the
//! floor closing free space: a sample at height `h` whose distance is below `h - margin(h)` is
//! nearer to something than to the floor, so that something lies within `sdf` of the sample.
//! The robot (a vertical cylinder of radius `R = robot_radius_m + buffer_m`) at cell `c` is
//! blocked when `|c - c'| + sdf(c', h) < R` for any sample `(c', h)` that passes that test.
//! `margin(h)` is measured on the field itself: the median and spread of `sdf - h` over the
//! grid (the learned floor's offset and noise; 0 for the exact field).
//!
//! With an observed space (a learned map's scan), depth points inside the robot's height band
//! block the disc of radius `R` around them, and a cell whose whole disc of radius `R` was
//! crossed by the scan's rays (low and high bands) with no point in it is free whatever the
//! map's SDF says there: map noise cannot close a passage the scan looked through, and it
//! cannot open one the scan saw blocked.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use serde::{Deserialize, Serialize};

use crate::grid::{Grid2, OccupancyGrid};
use crate::map::ObservedSpace;
use crate::math::{Vec2, Vec3};

use super::error::PlanError;
use super::field::SceneField;
use super::structured_goal::structured_scores;
use crate::map::Vocabulary;

/// Settings of the fine traversability grid. Defaults in brackets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TraversabilityConfig {
    /// Cell size of the fine grid, metres [0.05].
    pub cell_m: f32,
    /// Heights above the floor sampled with the floor-aware test, metres [0.03, 0.05, 0.09,
    /// 0.13, 0.18, 0.24, 0.31, 0.39: spacing such that every obstacle point 2 cm or more above
    /// the floor lies within ~3.5 cm of a sample, and one just above the drivable height so
    /// that a 2 cm plate is found within 1 cm (the disc test reads the vertical gap as
    /// horizontal distance; the gradient planner's waypoints lie anywhere in a fine cell);
    /// above them the planner's `sample_heights_m`].
    pub low_heights_m: Vec<f32>,
    /// Surfaces lower than this plus the margin above the floor are drivable (rugs,
    /// thresholds), metres [0.008: with the least margin 1.8 cm, 2 mm below the robot's 2 cm
    /// ground clearance ([`crate::physics::RobotConfig::ground_clearance_m`]); with 3 cm the
    /// exact field drove onto a floor plate of the webxr garage 2.05 cm high, which rapier
    /// counts as a contact]: a
    /// sample at height `h` counts an obstacle only when its SDF is below
    /// `h - step_height_m - margin`.
    pub step_height_m: f32,
    /// Least margin of the floor-aware test on top of the step height, metres [0.01].
    pub floor_margin_m: f32,
    /// The margin also covers the field's measured floor error: `-median + sigmas x spread` of
    /// `sdf - h` over the grid [3].
    pub floor_error_sigmas: f32,
    /// Use the field's observed space (carving and obstacle points) when it has one [true].
    pub use_observed: bool,
    /// Depth points a voxel of the observed space needs to count as occupied [2].
    pub min_hits: u32,
    /// ... and the share of its hits among its hits and misses [0.35: depth noise scatters a
    /// few points in front of a surface, where most rays pass].
    pub occupied_ratio: f32,
    /// A voxel counts as seen free with fewer than `min_hits` hits or at most this share of
    /// hits [0.05]; between `free_ratio` and `occupied_ratio` it is unknown and the SDF decides
    /// (thin table tops grazed by the rays above them, noise in front of walls).
    pub free_ratio: f32,
    /// Cells within this distance of a camera position of the scan are free whatever the SDF
    /// says (the scanning robot stood there; observed obstacle voxels still block), metres
    /// [0.1; 0 = off].
    pub trajectory_free_radius_m: f32,
    /// Clearance kept from occupied voxels' centres beyond the robot radius, metres [0.04: half
    /// a 5 cm column, and the capture's pose noise].
    pub hit_buffer_m: f32,
    /// Rays that must cross a column of the observed space in its low and in its high band
    /// (with no occupied voxel) for it to count as seen free [2].
    pub min_free_rays: u32,
    /// Columns of the observed space whose floor points lie higher than the floor around
    /// them block like occupied voxels ([`ObservedSpace::raised_columns`]); `None`: off.
    pub raised_floor: Option<RaisedFloorConfig>,
    /// Heights above the floor where text goals are also scored, above the robot's body,
    /// metres [1.6, 1.9: wall cabinets, the tops of wardrobes and shelves].
    pub goal_heights_m: Vec<f32>,
    /// With a scan, text goals are scored only in columns its rays reached or crossed at
    /// least this share as often as the median column, and at least once [0: only columns no
    /// ray reached are skipped. 0.1 drops the samples behind walls and outside the building,
    /// where a map's embeddings are untrained and only a few noisy depth points land, but on
    /// office_1 it also dropped the microwave on the counter (2-5 rays per column against a
    /// median of 3,839) and, on two generated apartments, nightstands beside the bed].
    pub goal_min_ray_share: f32,
}

impl Default for TraversabilityConfig {
    fn default() -> Self {
        Self {
            cell_m: 0.05,
            low_heights_m: vec![0.03, 0.05, 0.09, 0.13, 0.18, 0.24, 0.31, 0.39],
            step_height_m: 0.008,
            floor_margin_m: 0.01,
            floor_error_sigmas: 3.0,
            use_observed: true,
            min_hits: 2,
            occupied_ratio: 0.35,
            free_ratio: 0.05,
            hit_buffer_m: 0.04,
            trajectory_free_radius_m: 0.1,
            min_free_rays: 2,
            raised_floor: Some(RaisedFloorConfig::default()),
            goal_heights_m: vec![1.6, 1.9],
            goal_min_ray_share: 0.0,
        }
    }
}

/// When a column of the observed space counts as a raised floor (see
/// [`ObservedSpace::raised_columns`]). Defaults in brackets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RaisedFloorConfig {
    /// Least rise of the column's mean floor height over the floor around it, metres [0.015:
    /// the robot's 2 cm ground clearance ([`crate::physics::RobotConfig::ground_clearance_m`])
    /// less 5 mm; a 1 cm rug stays drivable, the webxr garage's 2-2.7 cm clutter and a 3 cm
    /// pedestal foot do not].
    pub min_rise_m: f32,
    /// Least floor points in the column [8].
    pub min_points: u32,
    /// The rise must also be this many standard errors of the column's mean [3: depth noise
    /// of 1-3 cm on a far floor does not raise it].
    pub sigmas: f32,
    /// Width of the window whose median column is the floor around, metres [1.0].
    pub window_m: f32,
    /// Raised neighbours (of eight) a raised column needs to count [2: a surface some 10 cm
    /// across; on a generated apartment single columns rose by 1.5-2 cm where a few far,
    /// tilted frames saw the floor].
    pub min_neighbours: u32,
    /// A raised column within this distance of one occupied in its low band (an obstacle's
    /// foot) does not count (the obstacle blocks there anyway), metres [0.1: twice the depth
    /// noise at 2 m].
    pub clear_of_occupied_m: f32,
}

impl Default for RaisedFloorConfig {
    fn default() -> Self {
        Self {
            min_rise_m: 0.015,
            min_points: 8,
            sigmas: 3.0,
            window_m: 1.0,
            min_neighbours: 2,
            clear_of_occupied_m: 0.1,
        }
    }
}

impl TraversabilityConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// [`PlanError::Invalid`] naming the field.
    pub fn validate(&self) -> Result<(), PlanError> {
        if !(self.cell_m.is_finite() && self.cell_m > 0.0) {
            return Err(PlanError::Invalid(format!(
                "traversability `cell_m` must be positive, found {}",
                self.cell_m
            )));
        }
        for (name, heights) in [
            ("low_heights_m", &self.low_heights_m),
            ("goal_heights_m", &self.goal_heights_m),
        ] {
            if heights.iter().any(|h| !(h.is_finite() && *h > 0.0)) {
                return Err(PlanError::Invalid(format!(
                    "traversability `{name}` must be positive heights"
                )));
            }
        }
        let mut non_negative = vec![
            ("step_height_m", self.step_height_m),
            ("hit_buffer_m", self.hit_buffer_m),
            ("trajectory_free_radius_m", self.trajectory_free_radius_m),
            ("occupied_ratio", self.occupied_ratio),
            ("free_ratio", self.free_ratio),
            ("floor_margin_m", self.floor_margin_m),
            ("floor_error_sigmas", self.floor_error_sigmas),
            ("goal_min_ray_share", self.goal_min_ray_share),
        ];
        if let Some(r) = &self.raised_floor {
            non_negative.extend([
                ("raised_floor.min_rise_m", r.min_rise_m),
                ("raised_floor.sigmas", r.sigmas),
                ("raised_floor.window_m", r.window_m),
                ("raised_floor.clear_of_occupied_m", r.clear_of_occupied_m),
            ]);
        }
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(PlanError::Invalid(format!(
                    "traversability `{name}` must be finite and >= 0, found {v}"
                )));
            }
        }
        Ok(())
    }
}

/// How each source of evidence decided the fine grid (cell counts), for reports and ablations.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TraversabilityStats {
    /// Fine cells.
    pub cells: usize,
    /// Cells the SDF test blocks.
    pub sdf_blocked: usize,
    /// Cells blocked by observed obstacle points.
    pub hit_blocked: usize,
    /// Cells the SDF test blocks but the scan carved free (opened).
    pub carved_open: usize,
    /// Cells blocked in the end.
    pub blocked: usize,
}

/// Why a fine cell is free or blocked ([`Traversability::evidence`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CellEvidence {
    /// Free: nothing seen within the robot's radius.
    Free,
    /// Blocked by the field's SDF (not carved free by the scan).
    Sdf,
    /// Blocked by the scan's obstacle points.
    Hits,
    /// The SDF blocks it, but the scan saw the robot's whole disc free: free.
    CarvedOpen,
}

/// The fine grid of robot-centre positions, `true` = the robot there touches something.
#[derive(Debug)]
pub struct Traversability {
    blocked: OccupancyGrid,
    evidence: Grid2<CellEvidence>,
    floor_z: f32,
    /// Per low height: the margin (step height included) its floor-aware test used, metres
    /// (`None`: height skipped, the step and the field's floor error leave it no room).
    margins_m: Vec<(f32, Option<f32>)>,
    /// [`Self::narrow_grid`].
    narrow: Option<OccupancyGrid>,
    stats: TraversabilityStats,
    /// Sample points near surfaces (|sdf| below 0.1 m, one fine cell in two along each axis),
    /// for text goals.
    surface_samples: Vec<Vec3>,
    /// What the grid keeps of the field's semantics at the surface samples.
    semantics: SurfaceSemantics,
    /// Similarity of the surface samples per query text (planners sharing this grid score a
    /// query once).
    similarity_cache: Mutex<HashMap<String, Arc<Vec<f32>>>>,
}

/// Distance from a sample to the surface it sees as nearer than the floor, per fine cell.
fn obstacle_distance(
    sdf: &[f32],
    per_cell: usize,
    heights: &[f32],
    margins: &[Option<f32>],
) -> Vec<f32> {
    sdf.chunks(per_cell)
        .map(|col| {
            col.iter()
                .zip(heights.iter().zip(margins))
                .filter_map(|(&d, (&h, m))| {
                    let m = (*m)?;
                    (d < h - m).then_some(d.max(0.0))
                })
                .fold(f32::INFINITY, f32::min)
        })
        .collect()
}

/// Per fine cell: whether `min over c' within radius of |c - c'| + dist(c')` is below
/// `radius` (the min-plus disc test).
fn disc_blocked(grid: &Grid2<f32>, radius: f32) -> Vec<bool> {
    let cell = grid.cell_m;
    let r = (radius / cell).ceil() as i64;
    let offsets: Vec<(i64, i64, f32)> = (-r..=r)
        .flat_map(|dy| (-r..=r).map(move |dx| (dx, dy)))
        .map(|(dx, dy)| (dx, dy, ((dx * dx + dy * dy) as f32).sqrt() * cell))
        .filter(|o| o.2 < radius)
        .collect();
    let (w, h) = (grid.width as i64, grid.height as i64);
    let mut out = vec![false; grid.data.len()];
    for (i, &d) in grid.data.iter().enumerate() {
        if !d.is_finite() || d >= radius {
            continue;
        }
        let (x, y) = ((i % grid.width) as i64, (i / grid.width) as i64);
        for &(dx, dy, o) in &offsets {
            let (cx, cy) = (x + dx, y + dy);
            if cx >= 0 && cy >= 0 && cx < w && cy < h && o + d < radius {
                out[(cy * w + cx) as usize] = true;
            }
        }
    }
    out
}

/// Median and robust spread (1.4826 MAD) of `values`.
fn median_spread(mut values: Vec<f32>) -> Option<(f32, f32)> {
    if values.is_empty() {
        return None;
    }
    values.sort_by(f32::total_cmp);
    let median = values[values.len() / 2];
    let mut dev: Vec<f32> = values.iter().map(|v| (v - median).abs()).collect();
    dev.sort_by(f32::total_cmp);
    Some((median, 1.4826 * dev[dev.len() / 2]))
}

/// The robot and clearances a [`Traversability`] grid is built for (the grid planner's
/// settings, [`crate::plan::GridPlannerConfig::footprint`]).
#[derive(Clone, Copy, Debug)]
pub struct Footprint<'a> {
    /// Robot radius, metres.
    pub robot_radius_m: f32,
    /// Extra clearance added to the radius, metres.
    pub buffer_m: f32,
    /// The narrow clearance of passages the buffer closes, metres (`None`: not searched).
    pub narrow_buffer_m: Option<f32>,
    /// Heights above the low heights covering the robot's body, metres.
    pub sample_heights_m: &'a [f32],
    /// The fine grid's settings.
    pub traversability: &'a TraversabilityConfig,
}

impl Traversability {
    /// Builds the fine grid of `field` over the floor rectangle `lo..hi` for a floor at
    /// `floor_z`, with the planner's robot: radius `robot_radius_m` keeping `buffer_m` of
    /// clearance from what the SDF shows (and [`TraversabilityConfig::hit_buffer_m`] from
    /// observed voxels), its body covered by `sample_heights_m` above the low heights, and the
    /// planner's [`TraversabilityConfig`].
    ///
    /// # Errors
    /// [`PlanError::Invalid`] for a bad config or a field that returns non-finite distances.
    pub fn new<F: SceneField + ?Sized>(
        field: &F,
        lo: Vec2,
        hi: Vec2,
        floor_z: f32,
        planner: &Footprint<'_>,
    ) -> Result<Self, PlanError> {
        let config = planner.traversability;
        let (robot_radius_m, sample_heights_m) = (planner.robot_radius_m, planner.sample_heights_m);
        config.validate()?;
        let radius_m = robot_radius_m + planner.buffer_m;
        if !(radius_m.is_finite() && radius_m > 0.0 && robot_radius_m >= 0.0) {
            return Err(PlanError::Invalid(format!(
                "the robot radius plus buffer must be positive, found {radius_m}"
            )));
        }
        let mut grid: Grid2<f32> = Grid2::covering(lo, hi, config.cell_m, f32::INFINITY);
        let low = config.low_heights_m.len();
        let heights: Vec<f32> = config
            .low_heights_m
            .iter()
            .chain(sample_heights_m)
            .copied()
            .collect();
        let per_cell = heights.len();
        let mut points = Vec::with_capacity(grid.data.len() * per_cell);
        for i in 0..grid.data.len() {
            let c = grid.cell_center(grid.cell_of_index(i));
            points.extend(heights.iter().map(|h| Vec3::new(c.x, c.y, floor_z + h)));
        }
        let sdf = field.sdf(&points)?;
        if sdf.len() != points.len() || sdf.iter().any(|d| !d.is_finite()) {
            return Err(PlanError::Invalid(
                "the field returned non-finite signed distances".into(),
            ));
        }
        // The floor-aware margins, measured per low height; the sample heights above use the
        // least margin (the floor is farther than the robot radius there).
        // The floor error is measured over open columns: the 30 % whose first sample above
        // the low heights sees the farthest surface (mostly the floor alone; a field that is
        // off everywhere by the same amount still has them).
        let first_high: Vec<f32> = sdf
            .chunks(per_cell)
            .filter_map(|c| c.get(low).copied())
            .collect();
        let open_from = {
            let mut sorted = first_high.clone();
            sorted.sort_by(f32::total_cmp);
            sorted.get(sorted.len() * 7 / 10).copied()
        };
        let open: Vec<bool> = sdf
            .chunks(per_cell)
            .map(|col| match (col.get(low), open_from) {
                (Some(v), Some(from)) => *v >= from,
                _ => true,
            })
            .collect();
        let mut margins = Vec::with_capacity(per_cell);
        let mut margins_m = Vec::with_capacity(low);
        for (k, &h) in heights.iter().enumerate() {
            let m = if k < low {
                let errors: Vec<f32> = sdf
                    .chunks(per_cell)
                    .zip(&open)
                    .filter(|(_, o)| **o)
                    .map(|(col, _)| col[k] - h)
                    .collect();
                let measured = median_spread(errors).map_or(0.0, |(med, spread)| {
                    -med + config.floor_error_sigmas * spread
                });
                let m = config.step_height_m + measured.max(config.floor_margin_m);
                // A margin that leaves less than a centimetre of detection range is useless.
                let m = (m < h - 0.01).then_some(m);
                margins_m.push((h, m));
                m
            } else {
                Some(config.step_height_m + config.floor_margin_m)
            };
            margins.push(m);
        }
        grid.data = obstacle_distance(&sdf, per_cell, &heights, &margins);
        let observed = field.observed().filter(|_| config.use_observed);
        let hit_radius_m = robot_radius_m + config.hit_buffer_m;
        let (blocked, evidence, stats) =
            blocked_cells(&grid, observed, config, hit_radius_m, radius_m);
        // The same with the narrow clearance: passages the full buffer closes.
        let narrow = match planner.narrow_buffer_m {
            Some(b) if b < planner.buffer_m => {
                let hit_radius_m = robot_radius_m + config.hit_buffer_m.min(b);
                let (narrow, _, _) =
                    blocked_cells(&grid, observed, config, hit_radius_m, robot_radius_m + b);
                Some(narrow)
            }
            _ => None,
        };
        let surface_samples = surface_samples(field, &blocked, &heights, &sdf, floor_z, config)?;
        let semantics = SurfaceSemantics::new(field, &surface_samples)?;
        Ok(Self {
            blocked,
            narrow,
            evidence,
            floor_z,
            margins_m,
            stats,
            surface_samples,
            semantics,
            similarity_cache: Mutex::new(HashMap::new()),
        })
    }

    /// The fine grid, `true` = the robot's centre cannot be there.
    pub fn grid(&self) -> &OccupancyGrid {
        &self.blocked
    }

    /// The fine grid with the planner's narrow clearance
    /// ([`GridPlannerConfig::narrow_buffer_m`]) instead of its buffer: where the robot's
    /// centre can be in a passage the buffer closes. `None` without a narrow clearance.
    pub fn narrow_grid(&self) -> Option<&OccupancyGrid> {
        self.narrow.as_ref()
    }

    /// Per fine cell, which evidence decided it.
    pub fn evidence(&self) -> &Grid2<CellEvidence> {
        &self.evidence
    }

    /// The floor height it was built for, metres.
    pub fn floor_z(&self) -> f32 {
        self.floor_z
    }

    /// Per low height, the floor-aware margin it used (`None`: skipped).
    pub fn margins_m(&self) -> &[(f32, Option<f32>)] {
        &self.margins_m
    }

    /// Cell counts per source of evidence.
    pub fn stats(&self) -> TraversabilityStats {
        self.stats
    }

    /// Points near surfaces where text goals are scored.
    pub fn surface_samples(&self) -> &[Vec3] {
        &self.surface_samples
    }

    /// The goal scores of `query` at [`Self::surface_samples`], computed once per query text
    /// (the field must be the one this grid was built from): for a field with a
    /// [`SceneField::vocabulary`], the classification margin of the label the query decodes
    /// to ([`Vocabulary::margins`]); else the field's similarity, from its embeddings when it
    /// has them.
    ///
    /// # Errors
    /// The field's similarity errors ([`PlanError::UnknownQuery`]).
    pub fn surface_scores<F: SceneField + ?Sized>(
        &self,
        field: &F,
        query: &str,
    ) -> Result<Arc<Vec<f32>>, PlanError> {
        let cached = |c: &Mutex<HashMap<String, Arc<Vec<f32>>>>| {
            c.lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner)
                .get(query)
                .cloned()
        };
        if let Some(v) = cached(&self.similarity_cache) {
            return Ok(v);
        }
        let v = Arc::new(self.semantics.scores(field, &self.surface_samples, query)?);
        self.similarity_cache
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .insert(query.to_string(), v.clone());
        Ok(v)
    }

    /// Whether the robot's centre at `p` touches something (outside the grid: yes).
    pub fn blocked_at(&self, p: Vec2) -> bool {
        self.blocked
            .cell_at(p)
            .is_none_or(|c| !self.blocked.is_free(c))
    }
}

/// The field's semantics at the surface samples, kept so that a text query costs one text
/// embedding and a pass over the samples.
#[derive(Debug)]
enum SurfaceSemantics {
    /// Nothing kept: each query is scored by [`SceneField::similarity`].
    Field,
    /// The field's unit embeddings, row-major: a query is scored by cosine.
    Embeddings(Vec<f32>),
    /// Each sample's score against every target of the field's vocabulary, row-major.
    Classified {
        vocabulary: Vocabulary,
        scores: Vec<f32>,
    },
}

impl SurfaceSemantics {
    fn new<F: SceneField + ?Sized>(field: &F, samples: &[Vec3]) -> Result<Self, PlanError> {
        let Some(embeddings) = field.embeddings(samples).transpose()? else {
            return Ok(Self::Field);
        };
        if samples.is_empty() || embeddings.len() % samples.len() != 0 {
            return Ok(Self::Field);
        }
        let dim = embeddings.len() / samples.len();
        match field.vocabulary().transpose()? {
            Some(vocabulary) if vocabulary.vectors.iter().all(|t| t.len() == dim) => {
                let mut scores = Vec::with_capacity(samples.len() * vocabulary.vectors.len());
                for e in embeddings.chunks(dim) {
                    scores.extend(
                        vocabulary
                            .vectors
                            .iter()
                            .map(|t| t.iter().zip(e).map(|(a, b)| a * b).sum::<f32>()),
                    );
                }
                Ok(Self::Classified { vocabulary, scores })
            }
            _ => Ok(Self::Embeddings(embeddings)),
        }
    }

    fn scores<F: SceneField + ?Sized>(
        &self,
        field: &F,
        samples: &[Vec3],
        query: &str,
    ) -> Result<Vec<f32>, PlanError> {
        let query_embedding = || field.query_embedding(query).transpose();
        match self {
            Self::Field => field.similarity(samples, query),
            Self::Embeddings(e) => match query_embedding()? {
                Some(q) if e.len() == q.len() * samples.len() => {
                    let n = q.iter().map(|x| x * x).sum::<f32>().sqrt().max(1e-12);
                    Ok(e.chunks(q.len())
                        .map(|r| r.iter().zip(&q).map(|(a, b)| a * b).sum::<f32>() / n)
                        .collect())
                }
                _ => field.similarity(samples, query),
            },
            Self::Classified { vocabulary, scores } => {
                let embed = |text: &str| field.query_embedding(text).transpose();
                if let Some(structured) =
                    structured_scores(query, samples, vocabulary, scores, &embed)?
                {
                    return Ok(structured);
                }
                let label = query_embedding()?
                    .as_deref()
                    .and_then(|q| vocabulary.decode_text(query, q))
                    .map(str::to_string);
                match label {
                    Some(label) => Ok(vocabulary.margins(scores, &label)),
                    None => field.similarity(samples, query),
                }
            }
        }
    }
}

/// Points near surfaces (|sdf| below 0.1 m) where text goals are scored: one fine cell in two
/// along each axis, at the grid's `heights` (whose distances `sdf` holds, `heights.len()` per
/// cell) and at `config.goal_heights_m` above them; with the field's observed space, only in
/// columns the scan observed ([`ObservedSpace::columns_observed`] with
/// [`TraversabilityConfig::goal_min_ray_share`]).
fn surface_samples<F: SceneField + ?Sized>(
    field: &F,
    grid: &OccupancyGrid,
    heights: &[f32],
    sdf: &[f32],
    floor_z: f32,
    config: &TraversabilityConfig,
) -> Result<Vec<Vec3>, PlanError> {
    let per_cell = heights.len();
    let cells: Vec<usize> = (0..grid.data.len())
        .filter(|&i| {
            let (x, y) = grid.cell_of_index(i);
            x % 2 == 0 && y % 2 == 0
        })
        .collect();
    let at = |i: usize, h: f32| {
        let c = grid.cell_center(grid.cell_of_index(i));
        Vec3::new(c.x, c.y, floor_z + h)
    };
    let high: Vec<Vec3> = cells
        .iter()
        .flat_map(|&i| config.goal_heights_m.iter().map(move |&h| at(i, h)))
        .collect();
    let high_sdf = field.sdf(&high)?;
    let per_high = config.goal_heights_m.len();
    // With a scan: only where it saw into from where it stood (a map's embeddings behind
    // walls and outside the building are untrained and must not win a text goal).
    let observed = field.observed().filter(|_| config.use_observed);
    let seen_columns = observed.map(|o| o.columns_observed(config.goal_min_ray_share));
    let seen = |i: usize| match (observed, &seen_columns) {
        (Some(o), Some(columns)) => o
            .index_at(grid.cell_center(grid.cell_of_index(i)))
            .is_some_and(|c| columns[c]),
        _ => true,
    };
    let mut out = Vec::new();
    for (k, &i) in cells.iter().enumerate() {
        if !seen(i) {
            continue;
        }
        let row = &sdf[i * per_cell..(i + 1) * per_cell];
        out.extend(
            heights
                .iter()
                .zip(row)
                .filter(|(_, d)| d.abs() < 0.1)
                .map(|(&h, _)| at(i, h)),
        );
        let high_row = high_sdf
            .get(k * per_high..(k + 1) * per_high)
            .unwrap_or(&[]);
        out.extend(
            config
                .goal_heights_m
                .iter()
                .zip(high_row)
                .filter(|(_, d)| d.abs() < 0.1)
                .map(|(&h, _)| at(i, h)),
        );
    }
    Ok(out)
}

/// Per fine cell: whether it lies within `radius_m` of a camera position of the scan.
fn travelled_cells(fine: &OccupancyGrid, observed: &ObservedSpace, radius_m: f32) -> Vec<bool> {
    let mut out = vec![false; fine.data.len()];
    if radius_m <= 0.0 {
        return out;
    }
    let reach = (radius_m / fine.cell_m).ceil() as i64;
    for xy in &observed.camera_xy {
        let p = Vec2::from(*xy);
        let Some((cx, cy)) = fine.cell_at(p) else {
            continue;
        };
        for dy in -reach..=reach {
            for dx in -reach..=reach {
                let (x, y) = (cx as i64 + dx, cy as i64 + dy);
                if x < 0 || y < 0 || x as usize >= fine.width || y as usize >= fine.height {
                    continue;
                }
                let cell = (x as usize, y as usize);
                if (fine.cell_center(cell) - p).length() <= radius_m {
                    out[fine.index(cell)] = true;
                }
            }
        }
    }
    out
}

/// Where the robot's centre cannot be, per fine cell of `distances` (each cell's distance to
/// the nearest obstacle the SDF test found): within `radius_m` of an SDF obstacle unless the
/// scan saw the disc open, or within `hit_radius_m` of observed depth points; with which
/// evidence decided each cell, and the counts.
fn blocked_cells(
    distances: &Grid2<f32>,
    observed: Option<&ObservedSpace>,
    config: &TraversabilityConfig,
    hit_radius_m: f32,
    radius_m: f32,
) -> (OccupancyGrid, Grid2<CellEvidence>, TraversabilityStats) {
    let sdf_blocked = disc_blocked(distances, radius_m);
    let mut blocked: OccupancyGrid = distances.map(|_, _| false);
    let mut evidence = distances.map(|_, _| CellEvidence::Free);
    let mut stats = TraversabilityStats {
        cells: blocked.data.len(),
        sdf_blocked: sdf_blocked.iter().filter(|b| **b).count(),
        ..TraversabilityStats::default()
    };
    match observed {
        Some(observed) => {
            let (hit_blocked, seen_open) =
                observed_layers(observed, config, hit_radius_m, radius_m);
            let at = |g: &OccupancyGrid, p: Vec2| g.cell_at(p).map(|c| g.data[g.index(c)]);
            let travelled = travelled_cells(&blocked, observed, config.trajectory_free_radius_m);
            for i in 0..blocked.data.len() {
                let p = blocked.cell_center(blocked.cell_of_index(i));
                let hit = at(&hit_blocked, p).unwrap_or(false);
                let open = at(&seen_open, p).unwrap_or(false) || travelled[i];
                stats.hit_blocked += usize::from(hit);
                stats.carved_open += usize::from(sdf_blocked[i] && open && !hit);
                blocked.data[i] = hit || (sdf_blocked[i] && !open);
                evidence.data[i] = match (hit, sdf_blocked[i], open) {
                    (true, _, _) => CellEvidence::Hits,
                    (false, true, true) => CellEvidence::CarvedOpen,
                    (false, true, false) => CellEvidence::Sdf,
                    (false, false, _) => CellEvidence::Free,
                };
            }
        }
        None => {
            for (e, &b) in evidence.data.iter_mut().zip(&sdf_blocked) {
                if b {
                    *e = CellEvidence::Sdf;
                }
            }
            blocked.data = sdf_blocked;
        }
    }
    stats.blocked = blocked.data.iter().filter(|b| **b).count();
    (blocked, evidence, stats)
}

/// The observed space's two layers on its own grid: where the robot's centre is within
/// `hit_radius_m` of a cell with `min_hits` points (blocked), and where its whole disc of
/// `carve_radius_m` was seen free (open).
fn observed_layers(
    observed: &ObservedSpace,
    config: &TraversabilityConfig,
    hit_radius_m: f32,
    carve_radius_m: f32,
) -> (OccupancyGrid, OccupancyGrid) {
    let cell = observed.cell_m();
    let origin = Vec2::from(observed.origin);
    let min_hits = config.min_hits.max(1);
    let layer = |value: &dyn Fn(usize) -> bool| {
        let mut g: Grid2<f32> =
            Grid2::filled(origin, cell, observed.width, observed.height, f32::INFINITY);
        for (i, d) in g.data.iter_mut().enumerate() {
            if value(i) {
                *d = 0.0;
            }
        }
        g
    };
    let ratio = config.occupied_ratio;
    let occupied: Vec<bool> = (0..observed.width * observed.height)
        .map(|i| observed.column_occupied(i, min_hits, ratio))
        .collect();
    let raised = config.raised_floor.as_ref().map(|r| {
        let feet: Vec<bool> = (0..occupied.len())
            .map(|i| {
                observed.column_occupied_below(i, min_hits, ratio, observed.config.low_band_top_m)
            })
            .collect();
        raised_floor(observed, r, &feet)
    });
    let is_raised = |i: usize| raised.as_ref().is_some_and(|r| r[i]);
    let hits = layer(&|i| is_raised(i) || occupied[i]);
    let unseen = layer(&|i| {
        is_raised(i)
            || !observed.column_seen_free(i, config.min_free_rays, min_hits, config.free_ratio)
    });
    let mut hit_blocked: OccupancyGrid =
        Grid2::filled(origin, cell, observed.width, observed.height, false);
    hit_blocked.data = disc_blocked(&hits, hit_radius_m);
    let mut open = hit_blocked.clone();
    open.data = disc_blocked(&unseen, carve_radius_m)
        .into_iter()
        .map(|b| !b)
        .collect();
    (hit_blocked, open)
}

/// Per column of `observed`, whether a raised floor blocks it: a raised column
/// ([`ObservedSpace::raised_columns`]) with at least [`RaisedFloorConfig::min_neighbours`]
/// raised neighbours (a surface, not one column's stray points) and no column occupied in
/// its low band (`feet`) within [`RaisedFloorConfig::clear_of_occupied_m`] (depth noise
/// scatters the points of a wall's or a cabinet's foot onto the floor in front of it, which
/// that obstacle blocks anyway; a screen above a pedestal's foot does not count), and the
/// eight neighbours of such a column (its mean rises with the share of it the surface
/// covers: a column raised by half the surface's height is half covered, and so may its
/// neighbours be).
fn raised_floor(observed: &ObservedSpace, config: &RaisedFloorConfig, feet: &[bool]) -> Vec<bool> {
    let raised = observed.raised_columns(
        config.min_rise_m,
        config.min_points,
        config.sigmas,
        config.window_m,
    );
    let (w, h) = (observed.width as i64, observed.height as i64);
    // Flagged columns within `r` columns of `i` (Chebyshev), `i` itself included.
    let count_around = |flags: &[bool], i: usize, r: i64| {
        let (x, y) = (i as i64 % w, i as i64 / w);
        ((y - r).max(0)..=(y + r).min(h - 1))
            .map(|cy| {
                ((x - r).max(0)..=(x + r).min(w - 1))
                    .filter(|&cx| flags[(cy * w + cx) as usize])
                    .count()
            })
            .sum::<usize>()
    };
    let gap = (config.clear_of_occupied_m / observed.cell_m()).round() as i64;
    let surface: Vec<bool> = (0..raised.len())
        .map(|i| {
            raised[i]
                && count_around(&raised, i, 1) > config.min_neighbours as usize
                && count_around(feet, i, gap) == 0
        })
        .collect();
    (0..raised.len())
        .map(|i| count_around(&surface, i, 1) > 0)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bad_raised_floor_config_names_its_field() {
        let mut config = TraversabilityConfig::default();
        config.validate().unwrap();
        if let Some(r) = config.raised_floor.as_mut() {
            r.window_m = f32::NAN;
        }
        let e = config.validate().unwrap_err().to_string();
        assert!(e.contains("raised_floor.window_m"), "{e}");
        config.raised_floor = None;
        config.validate().unwrap();
    }

    #[test]
    fn the_disc_test_blocks_exactly_within_the_radius() {
        let mut g: Grid2<f32> = Grid2::filled(Vec2::ZERO, 0.1, 21, 21, f32::INFINITY);
        // A surface 0.05 m from the centre cell's sample.
        *g.get_mut((10, 10)).unwrap() = 0.05;
        let b = disc_blocked(&g, 0.33);
        let at = |x: usize, y: usize| b[y * 21 + x];
        assert!(at(10, 10) && at(12, 10) && at(10, 12));
        // 0.2 + 0.05 < 0.33; 0.3 + 0.05 > 0.33.
        assert!(at(12, 10) && !at(13, 10));
        // Diagonal 0.2 x sqrt(2) = 0.283 + 0.05 = 0.333 >= 0.33: free.
        assert!(!at(12, 12));
    }

    #[test]
    fn median_and_spread_of_a_known_sample() {
        let (m, s) = median_spread(vec![1.0, 2.0, 3.0, 4.0, 100.0]).unwrap();
        assert_eq!(m, 3.0);
        assert!((s - 1.4826).abs() < 1e-5);
        assert!(median_spread(Vec::new()).is_none());
    }
}
