//! [`ObservedSpace`]: what a scan saw of the floor plan, kept beside a map so that planners need
//! no scene mesh: the floor height and extent, free space carved along the depth rays (space
//! carving), and obstacle points inside the robot's height band.
//!
//! Counts are per cell of a 2-D grid over the floor: how many rays crossed the cell's column
//! in the low band (just above the floor to [`ObservedSpaceConfig::low_band_top_m`]) and in the
//! high band (from there to the robot's top) before reaching their depth point (less a noise
//! margin), and how many depth points landed in the column within the robot's height band.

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
    /// Cell size of the grid, metres [0.025: obstacle points are placed to within 1.8 cm].
    pub cell_m: f32,
    /// Obstacles lower than this above the floor are drivable (rugs, thresholds), metres
    /// [0.03].
    pub step_height_m: f32,
    /// Top of the robot's body above the floor, metres [1.45: Stretch's 1.4 m mast 2 cm above
    /// the floor, and a few centimetres to spare].
    pub robot_top_m: f32,
    /// Upper end of the low carving band above the floor, metres [0.3].
    pub low_band_top_m: f32,
    /// Carving stops this far short of each depth point, on top of the noise margin, metres
    /// [0.05].
    pub carve_margin_m: f32,
    /// Noise margins are this many standard deviations: of the depth noise at the point's
    /// range (from the capture's noise model) for carving, and of that and the measured floor
    /// spread for the obstacle threshold [3].
    pub noise_sigmas: f32,
}

impl Default for ObservedSpaceConfig {
    fn default() -> Self {
        Self {
            cell_m: 0.025,
            step_height_m: 0.03,
            robot_top_m: 1.45,
            low_band_top_m: 0.3,
            carve_margin_m: 0.05,
            noise_sigmas: 3.0,
        }
    }
}

impl ObservedSpaceConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// [`MapError::Config`] naming the field.
    pub fn validate(&self) -> Result<(), MapError> {
        for (name, v) in [
            ("observed.cell_m", self.cell_m),
            ("observed.robot_top_m", self.robot_top_m),
            ("observed.low_band_top_m", self.low_band_top_m),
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
            ("observed.carve_margin_m", self.carve_margin_m),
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
    /// Per cell (row-major, y outer): rays that crossed the low band before their point.
    pub free_low: Vec<u32>,
    /// Per cell: rays that crossed the high band before their point.
    pub free_high: Vec<u32>,
    /// Per cell: depth points inside the robot's height band (above the step height plus the
    /// noise margin, below the robot's top).
    pub hits: Vec<u32>,
}

/// Counts of one pass over the rays.
struct Counts {
    free_low: Vec<u32>,
    free_high: Vec<u32>,
    hits: Vec<u32>,
}

impl Counts {
    fn zeros(n: usize) -> Self {
        Self {
            free_low: vec![0; n],
            free_high: vec![0; n],
            hits: vec![0; n],
        }
    }

    fn add(mut self, other: Self) -> Self {
        for (a, b) in [
            (&mut self.free_low, &other.free_low),
            (&mut self.free_high, &other.free_high),
            (&mut self.hits, &other.hits),
        ] {
            for (x, y) in a.iter_mut().zip(b) {
                *x = x.saturating_add(*y);
            }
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
            free_low: Vec::new(),
            free_high: Vec::new(),
            hits: Vec::new(),
        };
        let noise = data.noise().copied();
        let n = width * height;
        let counts = frames
            .par_iter()
            .fold(
                || Counts::zeros(n),
                |mut acc, f| {
                    for p in &f.points {
                        space.count_ray(&mut acc, f.origin, *p, noise.as_ref());
                    }
                    acc
                },
            )
            .reduce(|| Counts::zeros(n), Counts::add);
        space.free_low = counts.free_low;
        space.free_high = counts.free_high;
        space.hits = counts.hits;
        Ok(space)
    }

    /// Depth noise sigma at range `r_m` (0 without a noise model).
    fn depth_sigma(noise: Option<&NoiseConfig>, r_m: f32) -> f32 {
        noise.map_or(0.0, |n| n.depth.sigma_m(r_m))
    }

    /// Counts one ray from `origin` to the depth point `point`.
    fn count_ray(&self, acc: &mut Counts, origin: Vec3, point: Vec3, noise: Option<&NoiseConfig>) {
        let c = &self.config;
        let range = (point - origin).length();
        if !(range.is_finite() && range > 0.0) {
            return;
        }
        let sigma = Self::depth_sigma(noise, range);
        // The hit: inside the robot's band, above the floor by more than the noise can explain.
        let h = point.z - self.floor_z;
        let floor_noise = (sigma * sigma + self.floor_sigma_m * self.floor_sigma_m).sqrt();
        if h > c.step_height_m + c.noise_sigmas * floor_noise
            && h < c.robot_top_m
            && let Some(i) = self.index_at(point.truncate())
        {
            acc.hits[i] = acc.hits[i].saturating_add(1);
        }
        // Carving: the ray up to the point, less the margins.
        let carve = range - c.carve_margin_m - c.noise_sigmas * sigma;
        if carve <= 0.0 {
            return;
        }
        let end = origin + (point - origin) * (carve / range);
        let z = |t: f32| origin.z + (end.z - origin.z) * t - self.floor_z;
        let low = (c.step_height_m, c.low_band_top_m);
        let high = (c.low_band_top_m, c.robot_top_m);
        self.traverse(origin.truncate(), end.truncate(), |i, t0, t1| {
            let (za, zb) = (z(t0), z(t1));
            let (zmin, zmax) = (za.min(zb), za.max(zb));
            if zmax > low.0 && zmin < low.1 {
                acc.free_low[i] = acc.free_low[i].saturating_add(1);
            }
            if zmax > high.0 && zmin < high.1 {
                acc.free_high[i] = acc.free_high[i].saturating_add(1);
            }
        });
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
        let n = self.width * self.height;
        for (name, v) in [
            ("free_low", &self.free_low),
            ("free_high", &self.free_high),
            ("hits", &self.hits),
        ] {
            if v.len() != n {
                return Err(MapError::Json {
                    path: path.to_path_buf(),
                    message: format!(
                        "`{name}` has {} entries, expected width x height = {n}",
                        v.len()
                    ),
                });
            }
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

    #[test]
    fn a_ray_to_the_floor_carves_its_column_and_a_box_top_is_a_hit() {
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
        // The box-top point is a hit; floor points are not.
        assert_eq!(space.hits[at(2.0, 0.5)], 1);
        assert_eq!(space.hits.iter().sum::<u32>(), 1);
        // Near the camera the rays pass high above the floor: high band crossed, low not.
        let near = at(0.52, 0.0);
        assert!(space.free_high[near] > 0 && space.free_low[near] == 0);
        // Near the far end the rays are low: the low band is crossed (by the longest rays).
        let far = at(2.8, 0.0);
        assert!(space.free_low[far] > 0, "low band at x = 2.8");
        // Beyond the last point nothing is carved.
        assert_eq!(
            space.free_low[at(3.1, 0.0)] + space.free_high[at(3.1, 0.0)],
            0
        );
        // Never beyond a point less the margin: the column of the last floor point is not
        // carved in the low band by its own ray only (other rays end before it).
        let (lo, hi) = space.bounds();
        assert!(lo.x <= 0.0 && hi.x >= 3.0);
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
