//! Line of sight on an occupancy grid (Bresenham) and path shortcutting.

use super::grid2::{Cell, OccupancyGrid};

/// The cells of the Bresenham line from `a` to `b`, both included.
pub fn bresenham(a: Cell, b: Cell) -> Vec<Cell> {
    let (mut x, mut y) = (a.0 as i64, a.1 as i64);
    let (x1, y1) = (b.0 as i64, b.1 as i64);
    let dx = (x1 - x).abs();
    let dy = -(y1 - y).abs();
    let sx = if x < x1 { 1 } else { -1 };
    let sy = if y < y1 { 1 } else { -1 };
    let mut err = dx + dy;
    let mut cells = Vec::with_capacity((dx.max(-dy) + 1) as usize);
    loop {
        cells.push((x as usize, y as usize));
        if x == x1 && y == y1 {
            return cells;
        }
        let e2 = 2 * err;
        if e2 >= dy {
            err += dy;
            x += sx;
        }
        if e2 <= dx {
            err += dx;
            y += sy;
        }
    }
}

/// Whether the straight line from `a` to `b` crosses only free cells: every Bresenham cell is
/// free and every diagonal step on it is allowed (no squeezing between two blocked cells).
pub fn line_of_sight(grid: &OccupancyGrid, a: Cell, b: Cell) -> bool {
    let cells = bresenham(a, b);
    if !cells.iter().all(|&c| grid.is_free(c)) {
        return false;
    }
    cells.windows(2).all(|w| grid.can_step(w[0], w[1]))
}

/// Shortcuts a cell path: from each kept waypoint, jump to the farthest later waypoint still in
/// line of sight (the paper's smoothing). Keeps the first and last cells.
pub fn smooth_path(grid: &OccupancyGrid, path: &[Cell]) -> Vec<Cell> {
    let Some(&first) = path.first() else {
        return Vec::new();
    };
    let mut out = vec![first];
    let mut i = 0;
    while i + 1 < path.len() {
        let mut j = path.len() - 1;
        while j > i + 1 && !line_of_sight(grid, path[i], path[j]) {
            j -= 1;
        }
        out.push(path[j]);
        i = j;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Grid2;
    use crate::math::Vec2;

    #[test]
    fn bresenham_endpoints_and_connectivity() {
        for (a, b) in [
            ((0, 0), (7, 3)),
            ((7, 3), (0, 0)),
            ((2, 9), (2, 1)),
            ((0, 0), (5, 5)),
            ((3, 3), (3, 3)),
        ] {
            let line = bresenham(a, b);
            assert_eq!(line.first(), Some(&a));
            assert_eq!(line.last(), Some(&b));
            for w in line.windows(2) {
                assert!(w[0].0.abs_diff(w[1].0) <= 1 && w[0].1.abs_diff(w[1].1) <= 1);
            }
            let n = a.0.abs_diff(b.0).max(a.1.abs_diff(b.1)) + 1;
            assert_eq!(line.len(), n, "one cell per step of the major axis");
        }
    }

    #[test]
    fn walls_block_sight_and_smoothing_goes_around() {
        let mut g = Grid2::filled(Vec2::ZERO, 0.1, 10, 10, false);
        for y in 0..8 {
            *g.get_mut((5, y)).unwrap() = true;
        }
        assert!(!line_of_sight(&g, (0, 0), (9, 0)));
        assert!(line_of_sight(&g, (0, 9), (9, 9)));
        assert!(line_of_sight(&g, (0, 0), (4, 7)));
        // diagonal squeeze between (5,7) blocked and (4,8) blocked is not allowed
        *g.get_mut((4, 8)).unwrap() = true;
        assert!(!line_of_sight(&g, (4, 7), (5, 8)));
        let path = crate::grid::astar(&g, (0, 0), (9, 0)).unwrap();
        let smooth = smooth_path(&g, &path);
        assert!(smooth.len() < path.len());
        assert_eq!(smooth.first(), Some(&(0, 0)));
        assert_eq!(smooth.last(), Some(&(9, 0)));
        for w in smooth.windows(2) {
            assert!(line_of_sight(&g, w[0], w[1]));
        }
    }
}
