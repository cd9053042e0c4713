//! [`ObservedSpace`]: what a scan saw of the floor plan, kept beside a map so that planners need
//! no scene mesh: the floor height and extent, free space carved along the depth rays (space
//! carving), and obstacle points inside the robot's height band.
//!
//! Counts are per voxel of a grid over the floor (columns of [`ObservedSpaceConfig::cell_m`],
//! height bins of [`ObservedSpaceConfig::bin_m`] from the step height to the robot's top), as
//! in an occupancy map: a *hit* where a depth point landed, a *miss* where a ray passed on its
//! way to its point. A voxel is occupied when its hits are a large enough share of its hits and
//! misses: depth noise scatters a few points in front of a surface, but the rays to the surface
//! pass there too, so those voxels stay free and the obstacle stays where the surface is.

use std::path::Path;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::math::{Vec2, Vec3};
use crate::sensor::NoiseConfig;

use super::MapError;
use super::data::TrainingData;

/// File name of the observed space inside a map folder.
pub const OBSERVED_FILE: &str = "observed.json";

/// How an [`ObservedSpace`] is built. Defaults in brackets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ObservedSpaceConfig {
    /// Column size of the grid, metres [0.05].
    pub cell_m: f32,
    /// Height of a voxel, metres [0.1].
    pub bin_m: f32,
    /// Obstacles lower than this above the floor are drivable (rugs, thresholds), metres
    /// [0.03]: the voxels start here.
    pub step_height_m: f32,
    /// Top of the robot's body above the floor, metres [1.45: Stretch's 1.4 m mast 2 cm above
    /// the floor, and a few centimetres to spare]: the voxels end here.
    pub robot_top_m: f32,
    /// Voxels below this height above the floor form the low band, the rest the high band
    /// (a column counts as seen free when rays crossed both), metres [0.3].
    pub low_band_top_m: f32,
    /// A depth point is a hit only when it lies above the step height by more than this many
    /// standard deviations of its depth noise (from the capture's noise model) and of the
    /// measured floor spread [3].
    pub noise_sigmas: f32,
    /// Depth points within this height of the floor (either side) are the column's floor
    /// points, whose mean height tells a raised floor (a plate, a pedestal foot, clutter
    /// lower than the step height that still touches the robot) from the floor
    /// ([`ObservedSpace::raised_columns`]), metres [0.1].
    pub floor_band_m: f32,
}

impl Default for ObservedSpaceConfig {
    fn default() -> Self {
        Self {
            cell_m: 0.05,
            bin_m: 0.1,
            step_height_m: 0.03,
            robot_top_m: 1.45,
            low_band_top_m: 0.3,
            noise_sigmas: 3.0,
            floor_band_m: 0.1,
        }
    }
}

impl ObservedSpaceConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// [`MapError::InvalidConfig`] naming the field.
    pub fn validate(&self) -> Result<(), MapError> {
        for (name, v) in [
            ("observed.cell_m", self.cell_m),
            ("observed.bin_m", self.bin_m),
            ("observed.robot_top_m", self.robot_top_m),
            ("observed.low_band_top_m", self.low_band_top_m),
            ("observed.floor_band_m", self.floor_band_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(MapError::config(
                    name,
                    format!("must be positive, found {v}"),
                ));
            }
        }
        for (name, v) in [
            ("observed.step_height_m", self.step_height_m),
            ("observed.noise_sigmas", self.noise_sigmas),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(MapError::config(name, format!("must be >= 0, found {v}")));
            }
        }
        if !(self.step_height_m < self.low_band_top_m && self.low_band_top_m < self.robot_top_m) {
            return Err(MapError::config(
                "observed.low_band_top_m",
                format!(
                    "expected step_height_m < low_band_top_m < robot_top_m, found {} / {} / {}",
                    self.step_height_m, self.low_band_top_m, self.robot_top_m
                ),
            ));
        }
        Ok(())
    }

    /// Height bins per column.
    pub fn bins(&self) -> usize {
        (((self.robot_top_m - self.step_height_m) / self.bin_m).ceil() as usize).max(1)
    }
}

/// Free space and obstacle evidence from a scan, on a grid over the floor.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObservedSpace {
    /// How it was built.
    pub config: ObservedSpaceConfig,
    /// Estimated floor height (world z), metres: the densest 1 cm level of the depth points
    /// well below the cameras, refined by the mean of the points within 3 cm of it.
    pub floor_z: f32,
    /// Robust spread (1.4826 MAD) of the floor points around `floor_z`, metres: depth and pose
    /// noise as the data shows it.
    pub floor_sigma_m: f32,
    /// World position of the grid's lower corner, metres.
    pub origin: [f32; 2],
    /// Cells along x.
    pub width: usize,
    /// Cells along y.
    pub height: usize,
    /// Per voxel (column-major: `column * bins + bin`, columns row-major with y outer): depth
    /// points that landed in it (above the step height plus the noise margin).
    pub hits: Vec<u32>,
    /// Per voxel: rays that passed through it on the way to their point.
    pub misses: Vec<u32>,
    /// The reported camera position (x, y) of every frame, metres: where the scanning robot
    /// stood.
    #[serde(default)]
    pub camera_xy: Vec<[f32; 2]>,
    /// Per column: its floor points (within [`ObservedSpaceConfig::floor_band_m`] of
    /// `floor_z`). Empty in files written before it existed.
    #[serde(default)]
    pub floor_points: Vec<u32>,
    /// Per column: the sum of its floor points' heights above `floor_z`, in tenths of a
    /// millimetre (integers, so that the sums do not depend on the thread count).
    #[serde(default)]
    pub floor_sum: Vec<i64>,
    /// Per column: the sum of the squares of those heights, in (tenths of a millimetre)^2.
    #[serde(default)]
    pub floor_sq_sum: Vec<u64>,
}

/// Floor heights are summed in tenths of a millimetre.
const FLOOR_UNITS_PER_M: f32 = 10_000.0;

/// Counts of one pass over the rays.
struct Counts {
    hits: Vec<u32>,
    misses: Vec<u32>,
    floor_points: Vec<u32>,
    floor_sum: Vec<i64>,
    floor_sq_sum: Vec<u64>,
}

impl Counts {
    /// Zero counts for `voxels` voxels over `columns` columns.
    fn zeros(voxels: usize, columns: usize) -> Self {
        Self {
            hits: vec![0; voxels],
            misses: vec![0; voxels],
            floor_points: vec![0; columns],
            floor_sum: vec![0; columns],
            floor_sq_sum: vec![0; columns],
        }
    }

    fn add(mut self, other: Self) -> Self {
        for (a, b) in [
            (&mut self.hits, &other.hits),
            (&mut self.misses, &other.misses),
            (&mut self.floor_points, &other.floor_points),
        ] {
            for (x, y) in a.iter_mut().zip(b) {
                *x = x.saturating_add(*y);
            }
        }
        for (x, y) in self.floor_sum.iter_mut().zip(&other.floor_sum) {
            *x = x.saturating_add(*y);
        }
        for (x, y) in self.floor_sq_sum.iter_mut().zip(&other.floor_sq_sum) {
            *x = x.saturating_add(*y);
        }
        self
    }
}

impl ObservedSpace {
    /// Builds the observed space of `data` (the reported poses and depth points the map is
    /// trained on). Deterministic: counts are integer sums, independent of the thread count.
    ///
    /// # Errors
    /// A bad config, or data without points below the cameras (no floor seen).
    pub fn from_data(
        data: &dyn TrainingData,
        config: ObservedSpaceConfig,
    ) -> Result<Self, MapError> {
        config.validate()?;
        let frames: Vec<_> = (0..data.frame_count()).map(|i| data.frame(i)).collect();
        let (floor_z, floor_sigma_m) = estimate_floor(&frames).ok_or_else(|| MapError::Data {
            message: format!(
                "{}: no depth point lies 0.6 m or more below the cameras, so the floor height \
                 cannot be estimated",
                data.source()
            ),
        })?;
        let (mut lo, mut hi) = (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY));
        for f in &frames {
            for p in f.points.iter().chain(std::iter::once(&f.origin)) {
                lo = lo.min(p.truncate());
                hi = hi.max(p.truncate());
            }
        }
        let pad = Vec2::splat(config.cell_m);
        let (lo, hi) = (lo - pad, hi + pad);
        let width = ((hi.x - lo.x) / config.cell_m).ceil().max(1.0) as usize;
        let height = ((hi.y - lo.y) / config.cell_m).ceil().max(1.0) as usize;
        let mut space = Self {
            config,
            floor_z,
            floor_sigma_m,
            origin: lo.to_array(),
            width,
            height,
            hits: Vec::new(),
            misses: Vec::new(),
            floor_points: Vec::new(),
            floor_sum: Vec::new(),
            floor_sq_sum: Vec::new(),
            camera_xy: frames
                .iter()
                .map(|f| f.origin.truncate().to_array())
                .collect(),
        };
        let noise = data.noise().copied();
        let columns = width * height;
        let n = columns * space.config.bins();
        let counts = frames
            .par_iter()
            .fold(
                || Counts::zeros(n, columns),
                |mut acc, f| {
                    let offset = space.frame_floor_offset(f);
                    for p in &f.points {
                        space.count_ray(&mut acc, f.origin, *p, offset, noise.as_ref());
                    }
                    acc
                },
            )
            .reduce(|| Counts::zeros(n, columns), Counts::add);
        space.hits = counts.hits;
        space.misses = counts.misses;
        space.floor_points = counts.floor_points;
        space.floor_sum = counts.floor_sum;
        space.floor_sq_sum = counts.floor_sq_sum;
        Ok(space)
    }

    /// Where frame `f` puts the floor, relative to `floor_z`: the median height of its points
    /// within the floor band (0 without any). A frame's pose error moves all its points
    /// together, so that a column seen by few frames would rise or sink with them; its floor
    /// points count relative to this.
    fn frame_floor_offset(&self, f: &super::data::PreparedFrame) -> f32 {
        let band = self.config.floor_band_m;
        let mut low: Vec<f32> = f
            .points
            .iter()
            .map(|p| p.z - self.floor_z)
            .filter(|h| h.abs() < band)
            .collect();
        if low.is_empty() {
            return 0.0;
        }
        let mid = low.len() / 2;
        *low.select_nth_unstable_by(mid, f32::total_cmp).1
    }

    /// Depth noise sigma at range `r_m` (0 without a noise model).
    fn depth_sigma(noise: Option<&NoiseConfig>, r_m: f32) -> f32 {
        noise.map_or(0.0, |n| n.depth.sigma_m(r_m))
    }

    /// The height bin of a height above the floor, if inside the voxels.
    fn bin_of(&self, h: f32) -> Option<usize> {
        let c = &self.config;
        let k = ((h - c.step_height_m) / c.bin_m).floor();
        (k >= 0.0 && h < c.robot_top_m && (k as usize) < c.bins()).then_some(k as usize)
    }

    /// Counts one ray from `origin` to the depth point `point`: a hit in the point's voxel (when
    /// it is clear of the floor's noise), a miss in every voxel the ray crossed before it.
    ///
    /// Its height counts among the column's floor points (less `floor_offset`, the frame's own
    /// floor height) when it lies within the floor band.
    fn count_ray(
        &self,
        acc: &mut Counts,
        origin: Vec3,
        point: Vec3,
        floor_offset: f32,
        noise: Option<&NoiseConfig>,
    ) {
        let c = &self.config;
        let bins = c.bins();
        let range = (point - origin).length();
        if !(range.is_finite() && range > 0.0) {
            return;
        }
        let sigma = Self::depth_sigma(noise, range);
        let h = point.z - self.floor_z;
        let floor_noise = (sigma * sigma + self.floor_sigma_m * self.floor_sigma_m).sqrt();
        let end_cell = self.index_at(point.truncate());
        let end_bin = self.bin_of(h);
        let floor_h = h - floor_offset;
        if let Some(i) = end_cell
            && floor_h.abs() < c.floor_band_m
        {
            let units = (floor_h * FLOOR_UNITS_PER_M).round() as i64;
            acc.floor_points[i] = acc.floor_points[i].saturating_add(1);
            acc.floor_sum[i] = acc.floor_sum[i].saturating_add(units);
            acc.floor_sq_sum[i] = acc.floor_sq_sum[i].saturating_add(units.unsigned_abs().pow(2));
        }
        if h > c.step_height_m + c.noise_sigmas * floor_noise
            && let (Some(i), Some(b)) = (end_cell, end_bin)
        {
            acc.hits[i * bins + b] = acc.hits[i * bins + b].saturating_add(1);
        }
        let z = |t: f32| origin.z + (point.z - origin.z) * t - self.floor_z;
        self.traverse(origin.truncate(), point.truncate(), |i, t0, t1| {
            let (za, zb) = (z(t0), z(t1));
            let (Some(lo), Some(hi)) = (
                self.bin_of(za.min(zb).max(c.step_height_m)),
                self.bin_of(za.max(zb).min(c.robot_top_m - 1e-4)),
            ) else {
                return;
            };
            for b in lo..=hi {
                if Some(i) == end_cell && Some(b) == end_bin {
                    continue;
                }
                acc.misses[i * bins + b] = acc.misses[i * bins + b].saturating_add(1);
            }
        });
    }

    /// Per column, whether the scan's rays reached or crossed it as often as the room
    /// around it: its hits and misses together at least `min_share` of the median over the
    /// columns with any. `false` behind walls and outside the building, where only the odd
    /// noisy depth point reaches (a few rays against hundreds in the room) and a map's
    /// semantics were never supervised.
    pub fn columns_observed(&self, min_share: f32) -> Vec<bool> {
        let bins = self.config.bins();
        let n = self.width * self.height;
        let totals: Vec<u64> = (0..n)
            .map(|i| {
                let r = i * bins..(i + 1) * bins;
                let sum = |v: &[u32]| {
                    v.get(r.clone())
                        .map_or(0u64, |r| r.iter().map(|&x| u64::from(x)).sum())
                };
                sum(&self.hits) + sum(&self.misses)
            })
            .collect();
        let mut any: Vec<u64> = totals.iter().copied().filter(|&t| t > 0).collect();
        if any.is_empty() {
            return vec![false; n];
        }
        let mid = any.len() / 2;
        let median = *any.select_nth_unstable(mid).1;
        let least = (f64::from(min_share.max(0.0)) * median as f64).max(1.0);
        totals.iter().map(|&t| t as f64 >= least).collect()
    }

    /// Whether column `i` holds an occupied voxel: at least `min_hits` hits, and hits at least
    /// `occupied_ratio` of its hits and misses.
    pub fn column_occupied(&self, i: usize, min_hits: u32, occupied_ratio: f32) -> bool {
        self.column_occupied_below(i, min_hits, occupied_ratio, f32::INFINITY)
    }

    /// Whether column `i` holds an occupied voxel (as [`Self::column_occupied`]) starting
    /// below `top_m` above the floor: the foot of a wall or a cabinet, not a screen or a table
    /// top above the floor.
    pub fn column_occupied_below(
        &self,
        i: usize,
        min_hits: u32,
        occupied_ratio: f32,
        top_m: f32,
    ) -> bool {
        let c = &self.config;
        let bins = c.bins();
        (0..bins)
            .take_while(|&b| c.step_height_m + b as f32 * c.bin_m < top_m)
            .any(|b| {
                let (h, m) = (self.hits[i * bins + b], self.misses[i * bins + b]);
                h >= min_hits.max(1) && h as f32 >= occupied_ratio * (h + m) as f32
            })
    }

    /// Per column, whether its floor is raised: the mean height of its floor points lies at
    /// least `min_rise_m` above the floor around it (the median of the column means within
    /// `window_m`, so that a floor that slopes or sags does not count), from at least
    /// `min_points` points, and `sigmas` standard errors above it. Drivable-looking clutter
    /// lower than the step height (a plate, a pedestal's foot) lands here: its points are
    /// not hits, and the rays that graze over it count as misses of its voxel. All `false`
    /// for files written without floor points.
    pub fn raised_columns(
        &self,
        min_rise_m: f32,
        min_points: u32,
        sigmas: f32,
        window_m: f32,
    ) -> Vec<bool> {
        let n = self.width * self.height;
        if self.floor_points.len() != n || self.floor_sum.len() != n || self.floor_sq_sum.len() != n
        {
            return vec![false; n];
        }
        let min_points = min_points.max(2);
        // Mean and standard error per column, metres.
        let stats: Vec<Option<(f32, f32)>> = (0..n)
            .map(|i| {
                let k = self.floor_points[i];
                (k >= min_points).then(|| {
                    let k = f64::from(k);
                    let mean = self.floor_sum[i] as f64 / k;
                    let var = (self.floor_sq_sum[i] as f64 / k - mean * mean).max(0.0);
                    let se = (var / (k - 1.0)).sqrt();
                    let units = f64::from(FLOOR_UNITS_PER_M);
                    ((mean / units) as f32, (se / units) as f32)
                })
            })
            .collect();
        let r = (window_m / (2.0 * self.config.cell_m)).round().max(1.0) as i64;
        let (w, h) = (self.width as i64, self.height as i64);
        (0..n)
            .into_par_iter()
            .map(|i| {
                let Some((mean, se)) = stats[i] else {
                    return false;
                };
                if mean < min_rise_m {
                    return false;
                }
                let (x, y) = ((i % self.width) as i64, (i / self.width) as i64);
                let mut around: Vec<f32> = Vec::new();
                for cy in (y - r).max(0)..=(y + r).min(h - 1) {
                    for cx in (x - r).max(0)..=(x + r).min(w - 1) {
                        if let Some((m, _)) = stats[(cy * w + cx) as usize] {
                            around.push(m);
                        }
                    }
                }
                let mid = around.len() / 2;
                let local = *around.select_nth_unstable_by(mid, f32::total_cmp).1;
                let rise = mean - local;
                rise >= min_rise_m && rise >= sigmas * se
            })
            .collect()
    }

    /// Whether column `i` was seen free: every voxel has fewer than `min_hits` hits or at most
    /// `free_ratio` of its hits and misses (stricter than the occupied test: a voxel in
    /// between, such as a thin table top that rays graze just above, is neither), and at least
    /// `min_misses` misses in the low band and in the high band.
    pub fn column_seen_free(
        &self,
        i: usize,
        min_misses: u32,
        min_hits: u32,
        free_ratio: f32,
    ) -> bool {
        let c = &self.config;
        let bins = c.bins();
        let (mut low, mut high) = (0u32, 0u32);
        for b in 0..bins {
            let m = self.misses[i * bins + b];
            if c.step_height_m + b as f32 * c.bin_m < c.low_band_top_m {
                low = low.saturating_add(m);
            } else {
                high = high.saturating_add(m);
            }
        }
        let voxels_free = (0..bins).all(|b| {
            let (h, m) = (self.hits[i * bins + b], self.misses[i * bins + b]);
            h < min_hits.max(1) || h as f32 <= free_ratio * (h + m) as f32
        });
        low >= min_misses && high >= min_misses && voxels_free
    }

    /// Calls `visit(cell index, t0, t1)` for every cell the segment `a..b` crosses, with the
    /// segment parameters (0 at `a`, 1 at `b`) where it enters and leaves the cell
    /// (Amanatides-Woo traversal).
    fn traverse(&self, a: Vec2, b: Vec2, mut visit: impl FnMut(usize, f32, f32)) {
        let cell = self.config.cell_m;
        let o = Vec2::from(self.origin);
        let pa = (a - o) / cell;
        let pb = (b - o) / cell;
        let d = pb - pa;
        let (mut ix, mut iy) = (pa.x.floor() as i64, pa.y.floor() as i64);
        let (ex, ey) = (pb.x.floor() as i64, pb.y.floor() as i64);
        let step_x: i64 = if d.x > 0.0 { 1 } else { -1 };
        let step_y: i64 = if d.y > 0.0 { 1 } else { -1 };
        let delta_x = if d.x != 0.0 {
            1.0 / d.x.abs()
        } else {
            f32::INFINITY
        };
        let delta_y = if d.y != 0.0 {
            1.0 / d.y.abs()
        } else {
            f32::INFINITY
        };
        let next = |p: f32, i: i64, s: i64, delta: f32| {
            if delta.is_infinite() {
                f32::INFINITY
            } else if s > 0 {
                ((i + 1) as f32 - p) * delta
            } else {
                (p - i as f32) * delta
            }
        };
        let mut t_max_x = next(pa.x, ix, step_x, delta_x);
        let mut t_max_y = next(pa.y, iy, step_y, delta_y);
        let mut t = 0.0f32;
        let limit = (ex - ix).abs() + (ey - iy).abs() + 2;
        for _ in 0..=limit {
            let t_next = t_max_x.min(t_max_y).min(1.0);
            if ix >= 0 && iy >= 0 && (ix as usize) < self.width && (iy as usize) < self.height {
                visit(iy as usize * self.width + ix as usize, t, t_next);
            }
            if t_next >= 1.0 || (ix == ex && iy == ey) {
                return;
            }
            t = t_next;
            if t_max_x < t_max_y {
                ix += step_x;
                t_max_x += delta_x;
            } else {
                iy += step_y;
                t_max_y += delta_y;
            }
        }
    }

    /// The cell size, metres.
    pub fn cell_m(&self) -> f32 {
        self.config.cell_m
    }

    /// The floor rectangle the scan covers (`lo`, `hi`), metres.
    pub fn bounds(&self) -> (Vec2, Vec2) {
        let lo = Vec2::from(self.origin);
        let size = Vec2::new(self.width as f32, self.height as f32) * self.config.cell_m;
        (lo, lo + size)
    }

    /// The index of the cell containing `p`, if inside the grid.
    pub fn index_at(&self, p: Vec2) -> Option<usize> {
        let q = (p - Vec2::from(self.origin)) / self.config.cell_m;
        if !(q.x >= 0.0 && q.y >= 0.0) {
            return None;
        }
        let (ix, iy) = (q.x as usize, q.y as usize);
        (ix < self.width && iy < self.height).then_some(iy * self.width + ix)
    }

    /// The centre of cell `i`, metres.
    pub fn cell_center(&self, i: usize) -> Vec2 {
        let (ix, iy) = (i % self.width, i / self.width);
        Vec2::from(self.origin) + (Vec2::new(ix as f32, iy as f32) + 0.5) * self.config.cell_m
    }

    /// Checks that the arrays match the grid's size.
    fn check(&self, path: &Path) -> Result<(), MapError> {
        let n = self.width * self.height * self.config.bins();
        for (name, v) in [("hits", &self.hits), ("misses", &self.misses)] {
            if v.len() != n {
                return Err(MapError::Json {
                    path: path.to_path_buf(),
                    message: format!(
                        "`{name}` has {} entries, expected width x height x bins = {n}",
                        v.len()
                    ),
                });
            }
        }
        let columns = self.width * self.height;
        let lengths = [
            self.floor_points.len(),
            self.floor_sum.len(),
            self.floor_sq_sum.len(),
        ];
        if !(lengths == [0; 3] || lengths == [columns; 3]) {
            return Err(MapError::Json {
                path: path.to_path_buf(),
                message: format!(
                    "`floor_points`, `floor_sum` and `floor_sq_sum` must each have width x \
                     height = {columns} entries (or none)"
                ),
            });
        }
        if !(self.floor_z.is_finite() && self.config.cell_m > 0.0) {
            return Err(MapError::Json {
                path: path.to_path_buf(),
                message: "`floor_z` must be finite and `config.cell_m` positive".into(),
            });
        }
        Ok(())
    }

    /// Writes `dir/observed.json` (inside a folder being written atomically).
    ///
    /// # Errors
    /// [`MapError::Io`] naming the file.
    pub fn write(&self, dir: &Path) -> Result<(), MapError> {
        let path = dir.join(OBSERVED_FILE);
        let text = serde_json::to_string(self).map_err(|e| MapError::Json {
            path: path.clone(),
            message: e.to_string(),
        })?;
        std::fs::write(&path, text).map_err(|source| MapError::Io { path, source })
    }

    /// Reads `dir/observed.json`; `Ok(None)` when the map folder has none (maps written
    /// before it existed).
    ///
    /// # Errors
    /// An unreadable or malformed file, naming it.
    pub fn load(dir: &Path) -> Result<Option<Self>, MapError> {
        let path = dir.join(OBSERVED_FILE);
        if !path.is_file() {
            return Ok(None);
        }
        let text = std::fs::read_to_string(&path).map_err(|source| MapError::Io {
            path: path.clone(),
            source,
        })?;
        let space: Self = serde_json::from_str(&text).map_err(|e| MapError::Json {
            path: path.clone(),
            message: e.to_string(),
        })?;
        space.check(&path)?;
        Ok(Some(space))
    }
}

/// The floor height and its spread from the points at least 0.6 m below their camera: the
/// densest 1 cm level, refined by the mean of the points within 3 cm; spread = 1.4826 x the
/// median absolute deviation of the points within 10 cm.
fn estimate_floor(frames: &[&super::data::PreparedFrame]) -> Option<(f32, f32)> {
    let low: Vec<f32> = frames
        .iter()
        .flat_map(|f| {
            let limit = f.origin.z - 0.6;
            f.points.iter().map(|p| p.z).filter(move |z| *z < limit)
        })
        .filter(|z| z.is_finite())
        .collect();
    if low.is_empty() {
        return None;
    }
    let min = low.iter().copied().fold(f32::INFINITY, f32::min);
    let max = low.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let bins = (((max - min) / 0.01).ceil() as usize).clamp(1, 100_000);
    let mut hist = vec![0u32; bins + 1];
    for z in &low {
        hist[(((z - min) / 0.01) as usize).min(bins)] += 1;
    }
    let mode = hist
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(&a.0)))
        .map(|(i, _)| min + (i as f32 + 0.5) * 0.01)?;
    let near: Vec<f64> = low
        .iter()
        .filter(|z| (**z - mode).abs() <= 0.03)
        .map(|z| f64::from(*z))
        .collect();
    let floor = (near.iter().sum::<f64>() / near.len().max(1) as f64) as f32;
    let mut dev: Vec<f32> = low
        .iter()
        .filter(|z| (**z - floor).abs() <= 0.1)
        .map(|z| (z - floor).abs())
        .collect();
    dev.sort_by(f32::total_cmp);
    let mad = dev.get(dev.len() / 2).copied().unwrap_or(0.0);
    Some((floor, 1.4826 * mad))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::{InMemoryData, PreparedFrame};

    fn data(frames: Vec<PreparedFrame>) -> InMemoryData {
        InMemoryData {
            frames,
            objects: Vec::new(),
            noise: None,
            source: "test".into(),
        }
    }

    /// Misses of column `i` below / above the low band's top.
    fn misses(space: &ObservedSpace, i: usize) -> (u32, u32) {
        let c = &space.config;
        let bins = c.bins();
        (0..bins).fold((0, 0), |(lo, hi), b| {
            let m = space.misses[i * bins + b];
            if c.step_height_m + b as f32 * c.bin_m < c.low_band_top_m {
                (lo + m, hi)
            } else {
                (lo, hi + m)
            }
        })
    }

    #[test]
    fn a_ray_to_the_floor_misses_its_column_and_a_box_top_is_a_hit() {
        // Camera at 1.3 m above a floor at z = 0.2; points on the floor along +x, and one on a
        // box top 0.5 m high at x = 2.
        let origin = Vec3::new(0.0, 0.0, 1.5);
        let mut points: Vec<Vec3> = (1..=30)
            .map(|i| Vec3::new(0.1 * i as f32, 0.0, 0.2))
            .collect();
        points.push(Vec3::new(2.0, 0.5, 0.7));
        let f = PreparedFrame {
            origin,
            instance_ids: vec![0; points.len()],
            points,
        };
        let space =
            ObservedSpace::from_data(&data(vec![f]), ObservedSpaceConfig::default()).unwrap();
        assert!(
            (space.floor_z - 0.2).abs() < 1e-4,
            "floor {}",
            space.floor_z
        );
        let at = |x: f32, y: f32| space.index_at(Vec2::new(x, y)).unwrap();
        // The box-top point is a hit in the bin of 0.5 m; floor points are not hits.
        let bins = space.config.bins();
        assert_eq!(space.hits[at(2.0, 0.5) * bins + 4], 1);
        assert_eq!(space.hits.iter().sum::<u32>(), 1);
        assert!(space.column_occupied(at(2.0, 0.5), 1, 0.5));
        assert!(!space.column_occupied(at(1.0, 0.0), 1, 0.5));
        // Near the camera the rays to far points pass high above the floor: high band crossed.
        assert!(misses(&space, at(0.52, 0.0)).1 > 0);
        // Near the far end the rays are low: the low band is crossed.
        assert!(misses(&space, at(2.8, 0.0)).0 > 0, "low band at x = 2.8");
        let (lo, hi) = space.bounds();
        assert!(lo.x <= 0.0 && hi.x >= 3.0);
    }

    #[test]
    fn points_scattered_in_front_of_a_wall_do_not_move_it() {
        // Rays from x = 0 to a wall at x = 3 (points 0.8 m high), depth errors of up to 7 cm
        // either way; floor points so that the floor is found.
        let errors = [
            -0.07, -0.03, -0.02, -0.01, 0.0, 0.001, 0.01, 0.02, 0.03, 0.07,
        ];
        let frames = (0..20)
            .map(|k| {
                let y = 0.1 * k as f32;
                let origin = Vec3::new(0.0, y, 1.3);
                let mut points: Vec<Vec3> =
                    errors.iter().map(|e| Vec3::new(3.0 + e, y, 0.8)).collect();
                points.extend((10..20).map(|i| Vec3::new(0.1 * i as f32, y, 0.0)));
                PreparedFrame {
                    origin,
                    instance_ids: vec![0; points.len()],
                    points,
                }
            })
            .collect();
        let space =
            ObservedSpace::from_data(&data(frames), ObservedSpaceConfig::default()).unwrap();
        let at = |x: f32| space.index_at(Vec2::new(x, 1.0)).unwrap();
        // 7 cm in front: one point in ten lands there, nine rays pass: free.
        assert!(!space.column_occupied(at(2.925), 2, 0.35));
        // The wall's voxels: occupied.
        assert!(space.column_occupied(at(3.025), 2, 0.35));
        // A plain count of points would have blocked the column in front.
        let bins = space.config.bins();
        assert!(
            space.hits[at(2.925) * bins..(at(2.925) + 1) * bins]
                .iter()
                .sum::<u32>()
                >= 1
        );
    }

    #[test]
    fn traversal_visits_every_cell_of_a_diagonal_once_in_order() {
        let f = PreparedFrame {
            origin: Vec3::new(0.0, 0.0, 1.5),
            points: vec![Vec3::new(1.0, 1.0, 0.0), Vec3::new(-1.0, -1.0, 0.0)],
            instance_ids: vec![0, 0],
        };
        let space =
            ObservedSpace::from_data(&data(vec![f]), ObservedSpaceConfig::default()).unwrap();
        let mut last = -1.0f32;
        let mut cells = Vec::new();
        space.traverse(Vec2::new(0.01, 0.02), Vec2::new(0.97, 0.51), |i, t0, t1| {
            assert!(t0 >= last && t1 >= t0, "{t0} {t1}");
            last = t1;
            cells.push(i);
        });
        let mut unique = cells.clone();
        unique.dedup();
        assert_eq!(unique.len(), cells.len());
        assert_eq!(
            cells.first(),
            space.index_at(Vec2::new(0.01, 0.02)).as_ref()
        );
        assert_eq!(cells.last(), space.index_at(Vec2::new(0.97, 0.51)).as_ref());
        // |dx| + |dy| in cells: 19 + 10 crossings, 30 cells.
        assert_eq!(cells.len(), 30);
    }
}
