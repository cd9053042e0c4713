//! [`Grid2`]: a dense 2-D grid of cells over the floor plane.

use crate::math::Vec2;

/// A cell index `(ix, iy)`: column along world X, row along world Y.
pub type Cell = (usize, usize);

/// A dense 2-D grid over the floor: `width x height` square cells of `cell_m` metres whose
/// lower-left corner (cell `(0, 0)`) is at world `origin`.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid2<T> {
    /// World `(x, y)` of the lower-left corner of cell `(0, 0)`, metres.
    pub origin: Vec2,
    /// Cell edge length, metres.
    pub cell_m: f32,
    /// Number of columns (along X).
    pub width: usize,
    /// Number of rows (along Y).
    pub height: usize,
    /// Row-major values: `data[iy * width + ix]`.
    pub data: Vec<T>,
}

impl<T: Clone> Grid2<T> {
    /// A grid filled with `value`.
    pub fn filled(origin: Vec2, cell_m: f32, width: usize, height: usize, value: T) -> Self {
        Self {
            origin,
            cell_m,
            width,
            height,
            data: vec![value; width * height],
        }
    }

    /// A grid covering the rectangle `lo..hi` (metres) with cells of `cell_m`, filled with `value`.
    pub fn covering(lo: Vec2, hi: Vec2, cell_m: f32, value: T) -> Self {
        let size = (hi - lo).max(Vec2::ZERO);
        let width = ((size.x / cell_m).ceil() as usize).max(1);
        let height = ((size.y / cell_m).ceil() as usize).max(1);
        Self::filled(lo, cell_m, width, height, value)
    }

    /// A grid of the same geometry with values from `f(cell, value)`.
    pub fn map<U>(&self, mut f: impl FnMut(Cell, &T) -> U) -> Grid2<U> {
        let data = self
            .data
            .iter()
            .enumerate()
            .map(|(i, v)| f((i % self.width, i / self.width), v))
            .collect();
        Grid2 {
            origin: self.origin,
            cell_m: self.cell_m,
            width: self.width,
            height: self.height,
            data,
        }
    }
}

impl<T> Grid2<T> {
    /// The value at `cell`, or `None` outside the grid.
    pub fn get(&self, (ix, iy): Cell) -> Option<&T> {
        (ix < self.width && iy < self.height).then(|| &self.data[iy * self.width + ix])
    }

    /// Mutable value at `cell`, or `None` outside the grid.
    pub fn get_mut(&mut self, (ix, iy): Cell) -> Option<&mut T> {
        (ix < self.width && iy < self.height).then(|| &mut self.data[iy * self.width + ix])
    }

    /// The flat index of `cell` (which must be inside).
    pub fn index(&self, (ix, iy): Cell) -> usize {
        iy * self.width + ix
    }

    /// The cell of flat index `i`.
    pub fn cell_of_index(&self, i: usize) -> Cell {
        (i % self.width, i / self.width)
    }

    /// World `(x, y)` of the centre of `cell`, metres.
    pub fn cell_center(&self, (ix, iy): Cell) -> Vec2 {
        self.origin + Vec2::new(ix as f32 + 0.5, iy as f32 + 0.5) * self.cell_m
    }

    /// The cell containing world point `p`, or `None` outside the grid (or non-finite).
    pub fn cell_at(&self, p: Vec2) -> Option<Cell> {
        let q = (p - self.origin) / self.cell_m;
        if !q.is_finite() || q.x < 0.0 || q.y < 0.0 {
            return None;
        }
        let (ix, iy) = (q.x as usize, q.y as usize);
        (ix < self.width && iy < self.height).then_some((ix, iy))
    }

    /// The 8 neighbours of `cell` inside the grid, with their step length in cells (1 or √2).
    pub fn neighbours8(&self, (ix, iy): Cell) -> impl Iterator<Item = (Cell, f32)> + '_ {
        const STEPS: [(i64, i64); 8] = [
            (1, 0),
            (-1, 0),
            (0, 1),
            (0, -1),
            (1, 1),
            (1, -1),
            (-1, 1),
            (-1, -1),
        ];
        STEPS.iter().filter_map(move |&(dx, dy)| {
            let x = ix as i64 + dx;
            let y = iy as i64 + dy;
            if x < 0 || y < 0 || x >= self.width as i64 || y >= self.height as i64 {
                return None;
            }
            let cost = if dx != 0 && dy != 0 {
                std::f32::consts::SQRT_2
            } else {
                1.0
            };
            Some(((x as usize, y as usize), cost))
        })
    }
}

/// An occupancy grid: `true` = occupied (blocked), `false` = free.
pub type OccupancyGrid = Grid2<bool>;

impl Grid2<bool> {
    /// Whether `cell` is inside and free.
    pub fn is_free(&self, cell: Cell) -> bool {
        self.get(cell).is_some_and(|o| !o)
    }

    /// Whether the 8-connected move from `a` to its neighbour `b` is allowed: `b` free and, for a
    /// diagonal move, both orthogonal cells free too (no corner cutting).
    pub fn can_step(&self, a: Cell, b: Cell) -> bool {
        if !self.is_free(b) {
            return false;
        }
        if a.0 != b.0 && a.1 != b.1 {
            self.is_free((a.0, b.1)) && self.is_free((b.0, a.1))
        } else {
            true
        }
    }

    /// Grows occupied cells by `radius_m` (every cell whose centre lies within `radius_m` of an
    /// occupied cell's centre becomes occupied): the Minkowski sum with a disc.
    pub fn inflated(&self, radius_m: f32) -> Self {
        let r = (radius_m / self.cell_m).max(0.0);
        let ri = r.floor() as i64;
        let offsets: Vec<(i64, i64)> = (-ri..=ri)
            .flat_map(|dy| (-ri..=ri).map(move |dx| (dx, dy)))
            .filter(|&(dx, dy)| ((dx * dx + dy * dy) as f32) <= r * r + 1e-6)
            .collect();
        let mut out = self.clone();
        for iy in 0..self.height {
            for ix in 0..self.width {
                if !self.data[iy * self.width + ix] {
                    continue;
                }
                for &(dx, dy) in &offsets {
                    let (x, y) = (ix as i64 + dx, iy as i64 + dy);
                    if x >= 0 && y >= 0 && (x as usize) < self.width && (y as usize) < self.height {
                        out.data[y as usize * self.width + x as usize] = true;
                    }
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cell_centres_and_lookup_round_trip() {
        let g = Grid2::covering(Vec2::new(-1.0, 2.0), Vec2::new(1.0, 3.05), 0.1, 0u8);
        assert_eq!((g.width, g.height), (20, 11));
        let c = g.cell_center((3, 4));
        assert!((c - Vec2::new(-0.65, 2.45)).length() < 1e-5);
        assert_eq!(g.cell_at(c), Some((3, 4)));
        assert_eq!(g.cell_at(Vec2::new(-1.01, 2.5)), None);
        assert_eq!(g.cell_at(Vec2::new(f32::NAN, 2.5)), None);
    }

    #[test]
    fn inflation_is_a_disc() {
        let mut g = Grid2::filled(Vec2::ZERO, 0.1, 11, 11, false);
        *g.get_mut((5, 5)).unwrap() = true;
        let inflated = g.inflated(0.2);
        let count = inflated.data.iter().filter(|o| **o).count();
        assert_eq!(
            count, 13,
            "cells within 2 cells of the centre: 1 + 4 + 4 + 4"
        );
        assert!(inflated.get((7, 5)).copied().unwrap());
        assert!(!inflated.get((7, 6)).copied().unwrap());
    }
}
