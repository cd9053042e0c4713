//! [`ExploredGrid`]: the floor plan as the robot has seen it so far, carved ray by ray.
//!
//! Per cell of a fixed grid around the start, integer counts (so the result does not depend on
//! the order frames arrive in, nor on threads): a *hit* where a depth point landed inside the
//! robot's height band, a *miss* where a ray to a point crossed the cell inside the band, a
//! floor hit where a point landed on the floor. A cell is
//! - occupied when it has at least [`ExploredConfig::min_hits`] hits (a ray passing over a low
//!   obstacle on its way to a wall says nothing of the obstacle's height band, so misses never
//!   clear a hit; bumps of the robot count as hits, [`ExploredGrid::mark_obstacle`]),
//! - free when it is not occupied and a ray crossed it or ended on its floor (or the robot stood
//!   on it),
//! - unknown otherwise.
//!
//! Planning uses the free cells, shrunk by the robot's radius and a margin; a *frontier* is a
//! free cell next to an unknown one.

use serde::{Deserialize, Serialize};

use crate::grid::{Cell, Grid2, OccupancyGrid};
use crate::math::{Vec2, Vec3};

use super::AgentError;

/// How the explored grid is built. Defaults in brackets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExploredConfig {
    /// Cell edge, metres [0.05].
    pub cell_m: f32,
    /// Side of the square grid centred on the start pose, metres [40].
    pub extent_m: f32,
    /// Points lower than this above the floor are floor, metres [0.05].
    pub step_height_m: f32,
    /// Top of the robot above the floor, metres [1.45]: higher points are ignored.
    pub robot_top_m: f32,
    /// A cell is occupied when it has at least this many hits [1: the env's depth is exact
    /// with the `none` noise preset; raise it for noisy depth].
    pub min_hits: u32,
    /// Points up to this height above the floor are surfaces the map is asked about (wall
    /// cabinets above the robot), metres [2.5]; they never block the robot.
    pub max_surface_m: f32,
    /// Depth readings at or beyond this range are not used, metres [4.5] (far readings of a
    /// D435 are its least reliable).
    pub max_range_m: f32,
}

impl Default for ExploredConfig {
    fn default() -> Self {
        Self {
            cell_m: 0.05,
            extent_m: 40.0,
            step_height_m: 0.05,
            robot_top_m: 1.45,
            min_hits: 1,
            max_surface_m: 2.5,
            max_range_m: 4.5,
        }
    }
}

impl ExploredConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// [`AgentError::InvalidConfig`] naming the field.
    pub fn validate(&self) -> Result<(), AgentError> {
        for (name, v) in [
            ("explored.cell_m", self.cell_m),
            ("explored.extent_m", self.extent_m),
            ("explored.robot_top_m", self.robot_top_m),
            ("explored.max_range_m", self.max_range_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(AgentError::config(
                    name,
                    format!("expected a positive number, found {v}"),
                ));
            }
        }
        if !(self.step_height_m.is_finite()
            && self.step_height_m >= 0.0
            && self.step_height_m < self.robot_top_m)
        {
            return Err(AgentError::config(
                "explored.step_height_m",
                format!(
                    "expected 0 <= step_height_m < robot_top_m ({}), found {}",
                    self.robot_top_m, self.step_height_m
                ),
            ));
        }
        if self.min_hits == 0 {
            return Err(AgentError::config(
                "explored.min_hits",
                "expected at least 1 hit, found 0",
            ));
        }
        let cells = self.extent_m / self.cell_m;
        if cells > 4096.0 {
            return Err(AgentError::config(
                "explored.extent_m",
                format!("expected at most 4096 cells a side (extent_m / cell_m), found {cells:.0}"),
            ));
        }
        Ok(())
    }
}

/// What a cell of the [`ExploredGrid`] is known to be.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CellState {
    /// No ray has told anything.
    Unknown,
    /// Seen free (or stood on).
    Free,
    /// Seen occupied inside the robot's height band.
    Occupied,
}

/// The floor plan seen so far (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct ExploredGrid {
    config: ExploredConfig,
    floor_z: f32,
    hits: Grid2<u32>,
    misses: Grid2<u32>,
    floor: Grid2<u32>,
    /// Cells the robot's centre stood on, with the robot's radius around it.
    visited: Grid2<bool>,
    /// Per cell: the sum of its hits' heights above the floor (millimetres) for a mean height.
    hit_height_mm: Grid2<u64>,
    /// Per cell: the sum of its floor points' heights above the floor (millimetres, offset by
    /// [`HEIGHT_OFFSET_MM`] so that points a little below the floor stay positive).
    floor_height_mm: Grid2<u64>,
    /// Per cell: points above the robot's top (up to [`ExploredConfig::max_surface_m`]) and
    /// the sum of their heights (millimetres).
    high: Grid2<u32>,
    high_height_mm: Grid2<u64>,
    /// Lowest and highest cell touched so far (inclusive), `None` before any.
    touched: Option<(Cell, Cell)>,
}

impl ExploredGrid {
    /// An empty grid centred on `start` over a floor at height `floor_z`.
    ///
    /// # Errors
    /// A bad config.
    pub fn new(config: ExploredConfig, start: Vec2, floor_z: f32) -> Result<Self, AgentError> {
        config.validate()?;
        let half = Vec2::splat(0.5 * config.extent_m);
        let g = |v| Grid2::covering(start - half, start + half, config.cell_m, v);
        Ok(Self {
            hits: g(0),
            misses: g(0),
            floor: g(0),
            visited: Grid2::covering(start - half, start + half, config.cell_m, false),
            hit_height_mm: Grid2::covering(start - half, start + half, config.cell_m, 0),
            floor_height_mm: Grid2::covering(start - half, start + half, config.cell_m, 0),
            high: g(0),
            high_height_mm: Grid2::covering(start - half, start + half, config.cell_m, 0),
            floor_z,
            config,
            touched: None,
        })
    }

    /// The config.
    pub fn config(&self) -> &ExploredConfig {
        &self.config
    }

    /// The floor height (world z), metres.
    pub fn floor_z(&self) -> f32 {
        self.floor_z
    }

    /// Marks the disc of `radius_m` around the robot's centre `p` as stood on (free).
    pub fn mark_visited(&mut self, p: Vec2, radius_m: f32) {
        let r = (radius_m / self.config.cell_m).ceil() as i64;
        let Some((cx, cy)) = self.visited.cell_at(p) else {
            return;
        };
        for dy in -r..=r {
            for dx in -r..=r {
                let (x, y) = (cx as i64 + dx, cy as i64 + dy);
                if x < 0 || y < 0 {
                    continue;
                }
                let c = (x as usize, y as usize);
                if self.hits.cell_center(c).distance(p) <= radius_m
                    && let Some(v) = self.visited.get_mut(c)
                {
                    *v = true;
                    self.touch(c);
                }
            }
        }
    }

    /// Marks the cell at `p` occupied (the robot bumped into something there that no depth
    /// point showed), at the robot's mid height.
    pub fn mark_obstacle(&mut self, p: Vec2) {
        let Some(c) = self.hits.cell_at(p) else {
            return;
        };
        let i = self.hits.index(c);
        let add = self.config.min_hits;
        self.hits.data[i] = self.hits.data[i].saturating_add(add);
        self.hit_height_mm.data[i] = self.hit_height_mm.data[i]
            .saturating_add(u64::from(add) * (self.config.robot_top_m * 500.0) as u64);
        self.touch(c);
    }

    /// Counts the rays from the camera at `origin` to each of `points` (world, metres).
    pub fn add_rays(&mut self, origin: Vec3, points: &[Vec3]) {
        for &p in points {
            self.add_ray(origin, p);
        }
    }

    fn add_ray(&mut self, origin: Vec3, point: Vec3) {
        let c = &self.config;
        let range = (point - origin).length();
        if !(range.is_finite() && range > 0.0 && range < c.max_range_m) {
            return;
        }
        let h = point.z - self.floor_z;
        let Some(end) = self.hits.cell_at(point.truncate()) else {
            return;
        };
        if h >= c.robot_top_m {
            if h < c.max_surface_m {
                let i = self.high.index(end);
                self.high.data[i] = self.high.data[i].saturating_add(1);
                self.high_height_mm.data[i] = self.high_height_mm.data[i]
                    .saturating_add((h * 1000.0).round().max(0.0) as u64);
                self.touch(end);
            }
            return;
        }
        let hit = h >= c.step_height_m;
        let Some(start) = self.hits.cell_at(origin.truncate()) else {
            return;
        };
        self.touch(start);
        self.touch(end);
        for cell in crate::grid::bresenham(start, end) {
            if cell == end {
                break;
            }
            let i = self.misses.index(cell);
            self.misses.data[i] = self.misses.data[i].saturating_add(1);
        }
        let i = self.hits.index(end);
        if hit {
            self.hits.data[i] = self.hits.data[i].saturating_add(1);
            self.hit_height_mm.data[i] =
                self.hit_height_mm.data[i].saturating_add((h * 1000.0).round().max(0.0) as u64);
        } else {
            self.floor.data[i] = self.floor.data[i].saturating_add(1);
            self.floor_height_mm.data[i] = self.floor_height_mm.data[i]
                .saturating_add((h * 1000.0 + HEIGHT_OFFSET_MM).round().max(0.0) as u64);
        }
    }

    /// The state of cell index `i`.
    pub fn state_at(&self, i: usize) -> CellState {
        let hits = self.hits.data[i];
        let seen = hits
            .saturating_add(self.misses.data[i])
            .saturating_add(self.floor.data[i]);
        if hits >= self.config.min_hits {
            CellState::Occupied
        } else if seen > 0 || self.visited.data[i] {
            CellState::Free
        } else {
            CellState::Unknown
        }
    }

    fn touch(&mut self, c: Cell) {
        self.touched = Some(match self.touched {
            None => (c, c),
            Some((lo, hi)) => (
                (lo.0.min(c.0), lo.1.min(c.1)),
                (hi.0.max(c.0), hi.1.max(c.1)),
            ),
        });
    }

    /// The states of the cells around what was seen (the touched cells' bounding box padded
    /// by `pad` cells, clipped to the grid), as a grid of its own origin.
    pub fn window(&self, pad: usize) -> Grid2<CellState> {
        let Some((lo, hi)) = self.touched else {
            return Grid2::filled(self.hits.origin, self.hits.cell_m, 1, 1, CellState::Unknown);
        };
        let x0 = lo.0.saturating_sub(pad);
        let y0 = lo.1.saturating_sub(pad);
        let x1 = (hi.0 + pad).min(self.hits.width - 1);
        let y1 = (hi.1 + pad).min(self.hits.height - 1);
        let (w, h) = (x1 - x0 + 1, y1 - y0 + 1);
        let mut data = Vec::with_capacity(w * h);
        for iy in y0..=y1 {
            for ix in x0..=x1 {
                data.push(self.state_at(self.hits.index((ix, iy))));
            }
        }
        Grid2 {
            origin: self.hits.origin + Vec2::new(x0 as f32, y0 as f32) * self.hits.cell_m,
            cell_m: self.hits.cell_m,
            width: w,
            height: h,
            data,
        }
    }

    /// Whether the robot's centre stood within its radius of world point `p`.
    pub fn visited_at(&self, p: Vec2) -> bool {
        self.visited
            .cell_at(p)
            .is_some_and(|c| self.visited.data[self.visited.index(c)])
    }

    /// Where the robot may drive, on the grid of `states` (a [`Self::window`]): free cells
    /// farther than `clearance_m` from every occupied and unknown cell (`true` = blocked);
    /// cells the robot stood on stay drivable unless an occupied cell lies within the
    /// clearance.
    pub fn traversable(&self, states: &Grid2<CellState>, clearance_m: f32) -> OccupancyGrid {
        let blocked = inflate_edges(states, clearance_m, |s| s != CellState::Free);
        let obstacles = inflate_edges(states, clearance_m, |s| s == CellState::Occupied);
        let mut grid = blocked;
        for (i, v) in grid.data.iter_mut().enumerate() {
            let c = states.cell_center(states.cell_of_index(i));
            if *v && !obstacles.data[i] && self.visited_at(c) {
                *v = false;
            }
        }
        grid
    }

    /// Cells of `states` (a [`Self::window`]) within `radius_m` of an unknown cell.
    pub fn near_unknown(states: &Grid2<CellState>, radius_m: f32) -> OccupancyGrid {
        inflate_edges(states, radius_m, |s| s == CellState::Unknown)
    }

    /// Free cells of `states` (a [`Self::window`]) with an unknown 4-neighbour.
    pub fn frontiers(states: &Grid2<CellState>) -> Vec<Cell> {
        let mut out = Vec::new();
        for iy in 1..states.height.saturating_sub(1) {
            for ix in 1..states.width.saturating_sub(1) {
                if states.data[iy * states.width + ix] != CellState::Free {
                    continue;
                }
                let unknown = [(ix + 1, iy), (ix - 1, iy), (ix, iy + 1), (ix, iy - 1)]
                    .iter()
                    .any(|&c| states.data[states.index(c)] == CellState::Unknown);
                if unknown {
                    out.push((ix, iy));
                }
            }
        }
        out
    }

    /// Occupied cells with their mean hit point (world, metres): the surfaces seen.
    pub fn surface_points(&self) -> Vec<Vec3> {
        let mut out = Vec::new();
        let Some((lo, hi)) = self.touched else {
            return out;
        };
        for i in (lo.1..=hi.1)
            .flat_map(|y| (lo.0..=hi.0).map(move |x| (x, y)))
            .map(|c| self.hits.index(c))
        {
            if self.state_at(i) != CellState::Occupied {
                continue;
            }
            let cell = self.hits.cell_of_index(i);
            let xy = self.hits.cell_center(cell);
            let h = self.hit_height_mm.data[i] as f32 / 1000.0 / self.hits.data[i] as f32;
            out.push(Vec3::new(xy.x, xy.y, self.floor_z + h));
        }
        out
    }

    /// The points the map's semantics are asked about, in three groups: the surfaces of
    /// [`Self::surface_points`]; the floor-level surfaces (each free cell's mean floor point:
    /// rugs, mats); the surfaces above the robot (each cell's mean point between the robot's
    /// top and [`ExploredConfig::max_surface_m`]: wall cabinets, shelves).
    pub fn semantic_points(&self) -> [Vec<Vec3>; 3] {
        let mut floor = Vec::new();
        let mut high = Vec::new();
        if let Some((lo, hi)) = self.touched {
            for c in (lo.1..=hi.1).flat_map(|y| (lo.0..=hi.0).map(move |x| (x, y))) {
                let i = self.hits.index(c);
                let xy = self.hits.cell_center(c);
                if self.floor.data[i] > 0 && self.state_at(i) == CellState::Free {
                    let h = (self.floor_height_mm.data[i] as f32 / self.floor.data[i] as f32
                        - HEIGHT_OFFSET_MM)
                        / 1000.0;
                    floor.push(Vec3::new(xy.x, xy.y, self.floor_z + h));
                }
                if self.high.data[i] > 0 {
                    let h = self.high_height_mm.data[i] as f32 / 1000.0 / self.high.data[i] as f32;
                    high.push(Vec3::new(xy.x, xy.y, self.floor_z + h));
                }
            }
        }
        [self.surface_points(), floor, high]
    }

    /// Cell of a world point.
    pub fn cell_at(&self, p: Vec2) -> Option<Cell> {
        self.hits.cell_at(p)
    }

    /// Centre of a cell.
    pub fn cell_center(&self, c: Cell) -> Vec2 {
        self.hits.cell_center(c)
    }
}

/// Offset of the summed floor heights, millimetres (floor points may lie below the floor).
const HEIGHT_OFFSET_MM: f32 = 1000.0;

/// Cells within `radius_m` (centre to centre) of a cell where `blocked` holds: only the
/// blocked cells with an unblocked 4-neighbour are grown (the others lie inside what they
/// grow), so the cost follows the boundary, not the area.
fn inflate_edges(
    states: &Grid2<CellState>,
    radius_m: f32,
    blocked: impl Fn(CellState) -> bool,
) -> OccupancyGrid {
    let mut out: OccupancyGrid = states.map(|_, s| blocked(*s));
    let r = (radius_m / states.cell_m).max(0.0);
    let ri = r.floor() as i64;
    let offsets: Vec<(i64, i64)> = (-ri..=ri)
        .flat_map(|dy| (-ri..=ri).map(move |dx| (dx, dy)))
        .filter(|&(dx, dy)| ((dx * dx + dy * dy) as f32) <= r * r + 1e-6)
        .collect();
    let (w, h) = (states.width as i64, states.height as i64);
    let is_blocked = |x: i64, y: i64| {
        x < 0 || y < 0 || x >= w || y >= h || blocked(states.data[(y * w + x) as usize])
    };
    for y in 0..h {
        for x in 0..w {
            if !is_blocked(x, y) {
                continue;
            }
            let edge = [(1, 0), (-1, 0), (0, 1), (0, -1)]
                .iter()
                .any(|&(dx, dy)| !is_blocked(x + dx, y + dy));
            if !edge {
                continue;
            }
            for &(dx, dy) in &offsets {
                let (u, v) = (x + dx, y + dy);
                if u >= 0 && v >= 0 && u < w && v < h {
                    out.data[(v * w + u) as usize] = true;
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_ray_carves_free_cells_and_marks_its_end() {
        let mut g = ExploredGrid::new(ExploredConfig::default(), Vec2::ZERO, 0.0).unwrap();
        // A wall point 2 m ahead at 0.5 m height, from a camera 1.3 m up.
        g.add_rays(Vec3::new(0.0, 0.0, 1.3), &[Vec3::new(2.0, 0.0, 0.5)]);
        let s = g.window(40);
        let at = |x: f32| s.data[s.index(s.cell_at(Vec2::new(x, 0.0)).unwrap())];
        assert_eq!(at(1.0), CellState::Free);
        assert_eq!(at(2.0), CellState::Occupied);
        assert_eq!(at(3.0), CellState::Unknown);
        assert!(!ExploredGrid::frontiers(&s).is_empty());
        assert_eq!(g.surface_points().len(), 1);
        // A ray over a low obstacle to a wall behind it does not clear the obstacle.
        g.add_rays(
            Vec3::new(0.0, 0.0, 1.3),
            &[Vec3::new(2.0, 0.0, 0.3), Vec3::new(4.0, 0.0, 1.0)],
        );
        let s = g.window(40);
        assert_eq!(
            s.data[s.index(s.cell_at(Vec2::new(2.0, 0.0)).unwrap())],
            CellState::Occupied
        );
    }

    #[test]
    fn a_bad_field_is_named() {
        let c = ExploredConfig {
            min_hits: 0,
            ..ExploredConfig::default()
        };
        let e = ExploredGrid::new(c, Vec2::ZERO, 0.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("explored.min_hits"), "{e}");
    }
}
