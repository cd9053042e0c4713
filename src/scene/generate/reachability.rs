//! A 2-D occupancy grid of a floor plan and a flood fill of where the robot's centre can go.
//!
//! Entry points: [`OccupancyGrid`] ([`OccupancyGrid::block_rect`], [`OccupancyGrid::flood_fill`]).

use std::collections::VecDeque;

use crate::math::Vec2;

use super::layout::Rect;

/// A regular grid of square cells over a rectangle; a cell is blocked when the robot's centre
/// may not be there.
#[derive(Clone, Debug, PartialEq)]
pub struct OccupancyGrid {
    /// Lower corner of cell `(0, 0)`.
    pub origin: Vec2,
    /// Cell edge length, metres.
    pub cell_m: f32,
    /// Cells along X.
    pub nx: usize,
    /// Cells along Y.
    pub ny: usize,
    /// Row-major (`j * nx + i`) blocked flags.
    pub blocked: Vec<bool>,
}

impl OccupancyGrid {
    /// An empty grid covering `bounds` with cells of `cell_m` metres.
    pub fn new(bounds: Rect, cell_m: f32) -> Self {
        let size = bounds.size();
        let nx = ((size.x / cell_m).ceil() as usize).max(1);
        let ny = ((size.y / cell_m).ceil() as usize).max(1);
        Self {
            origin: bounds.min,
            cell_m,
            nx,
            ny,
            blocked: vec![false; nx * ny],
        }
    }

    /// The centre of cell `(i, j)`.
    pub fn center(&self, i: usize, j: usize) -> Vec2 {
        self.origin
            + Vec2::new(
                (i as f32 + 0.5) * self.cell_m,
                (j as f32 + 0.5) * self.cell_m,
            )
    }

    /// The cell containing `p`, if inside the grid.
    pub fn cell_of(&self, p: Vec2) -> Option<(usize, usize)> {
        let q = (p - self.origin) / self.cell_m;
        if q.x < 0.0 || q.y < 0.0 {
            return None;
        }
        let (i, j) = (q.x as usize, q.y as usize);
        (i < self.nx && j < self.ny).then_some((i, j))
    }

    /// Blocks every cell whose centre lies within `radius` of `rect` (an obstacle footprint
    /// inflated by the robot radius).
    pub fn block_rect(&mut self, rect: Rect, radius: f32) {
        let grown = rect.inflated(radius);
        let lo = ((grown.min - self.origin) / self.cell_m - Vec2::splat(0.5)).floor();
        let hi = ((grown.max - self.origin) / self.cell_m - Vec2::splat(0.5)).ceil();
        let (i0, j0) = (lo.x.max(0.0) as usize, lo.y.max(0.0) as usize);
        let i1 = (hi.x.max(-1.0) as i64).min(self.nx as i64 - 1);
        let j1 = (hi.y.max(-1.0) as i64).min(self.ny as i64 - 1);
        if i1 < 0 || j1 < 0 {
            return;
        }
        for j in j0..=j1 as usize {
            for i in i0..=i1 as usize {
                if rect.distance(self.center(i, j)) <= radius {
                    self.blocked[j * self.nx + i] = true;
                }
            }
        }
    }

    /// The cells reachable from `start` through free cells (4-connected), as flags in the
    /// grid's layout; all `false` when `start` is outside the grid or blocked.
    pub fn flood_fill(&self, start: (usize, usize)) -> Vec<bool> {
        let mut reached = vec![false; self.blocked.len()];
        let (si, sj) = start;
        if si >= self.nx || sj >= self.ny || self.blocked[sj * self.nx + si] {
            return reached;
        }
        let mut queue = VecDeque::from([(si, sj)]);
        reached[sj * self.nx + si] = true;
        while let Some((i, j)) = queue.pop_front() {
            let mut visit = |a: usize, b: usize| {
                let k = b * self.nx + a;
                if !self.blocked[k] && !reached[k] {
                    reached[k] = true;
                    queue.push_back((a, b));
                }
            };
            if i > 0 {
                visit(i - 1, j);
            }
            if i + 1 < self.nx {
                visit(i + 1, j);
            }
            if j > 0 {
                visit(i, j - 1);
            }
            if j + 1 < self.ny {
                visit(i, j + 1);
            }
        }
        reached
    }

    /// The free cell inside `area` nearest to its centre (ties broken by index), if any.
    pub fn free_cell_near_center(&self, area: Rect) -> Option<(usize, usize)> {
        let c = area.center();
        let mut best: Option<((usize, usize), f32)> = None;
        for j in 0..self.ny {
            for i in 0..self.nx {
                let p = self.center(i, j);
                if self.blocked[j * self.nx + i] || !area.contains(p) {
                    continue;
                }
                let d = p.distance_squared(c);
                if best.is_none_or(|(_, bd)| d < bd) {
                    best = Some(((i, j), d));
                }
            }
        }
        best.map(|(cell, _)| cell)
    }

    /// The area (square metres) of `reached` cells whose centres lie in `area`.
    pub fn reached_area(&self, reached: &[bool], area: Rect) -> f32 {
        let mut n = 0usize;
        for j in 0..self.ny {
            for i in 0..self.nx {
                if reached[j * self.nx + i] && area.contains(self.center(i, j)) {
                    n += 1;
                }
            }
        }
        n as f32 * self.cell_m * self.cell_m
    }

    /// Whether some reached cell centre lies within `distance` of `rect`.
    pub fn reaches_near(&self, reached: &[bool], rect: Rect, distance: f32) -> bool {
        let grown = rect.inflated(distance);
        let lo = ((grown.min - self.origin) / self.cell_m)
            .floor()
            .max(Vec2::ZERO);
        let hi = ((grown.max - self.origin) / self.cell_m).ceil();
        if hi.x < 0.0 || hi.y < 0.0 {
            return false;
        }
        let (i0, j0) = (lo.x as usize, lo.y as usize);
        let i1 = (hi.x as usize).min(self.nx.saturating_sub(1));
        let j1 = (hi.y as usize).min(self.ny.saturating_sub(1));
        (j0..=j1).any(|j| {
            (i0..=i1)
                .any(|i| reached[j * self.nx + i] && rect.distance(self.center(i, j)) <= distance)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_wall_with_a_gap_passes_only_when_the_gap_is_wide_enough() {
        let bounds = Rect::new(Vec2::ZERO, Vec2::new(4.0, 2.0));
        for (gap, passes) in [(1.0, true), (0.5, false)] {
            let mut g = OccupancyGrid::new(bounds, 0.05);
            // Wall at x = 2 from y = 0 to 2 with a gap centred at y = 1.
            g.block_rect(
                Rect::new(Vec2::new(1.95, 0.0), Vec2::new(2.05, 1.0 - gap / 2.0)),
                0.28,
            );
            g.block_rect(
                Rect::new(Vec2::new(1.95, 1.0 + gap / 2.0), Vec2::new(2.05, 2.0)),
                0.28,
            );
            let start = g.cell_of(Vec2::new(0.5, 1.0)).unwrap();
            let reached = g.flood_fill(start);
            let right = Rect::new(Vec2::new(2.5, 0.0), Vec2::new(4.0, 2.0));
            assert_eq!(g.reached_area(&reached, right) > 0.5, passes, "gap {gap}");
        }
    }

    #[test]
    fn inflation_blocks_exactly_within_radius() {
        let mut g = OccupancyGrid::new(Rect::new(Vec2::ZERO, Vec2::splat(2.0)), 0.1);
        g.block_rect(Rect::new(Vec2::splat(0.95), Vec2::splat(1.05)), 0.3);
        // Cell centres at 0.05 + 0.1 k; distance from centre (1.25, 1.05) to the rect is 0.2.
        let (i, j) = g.cell_of(Vec2::new(1.25, 1.05)).unwrap();
        assert!(g.blocked[j * g.nx + i]);
        let (i, j) = g.cell_of(Vec2::new(1.45, 1.05)).unwrap();
        assert!(!g.blocked[j * g.nx + i]);
    }
}
