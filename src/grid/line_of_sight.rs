//! Line of sight on an occupancy grid (Bresenham between cells, exact for segments between
//! arbitrary points) and path shortcutting.

use crate::math::Vec2;

use super::grid2::{Cell, OccupancyGrid};

/// How close, in cells, a segment may pass a cell's square and still count as touching it in
/// [`segment_is_free`]: a little float slack on the conservative side.
const TOUCH_EPS_CELLS: f64 = 1e-4;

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

/// Whether the straight segment between the world points `a` and `b` (metres, anywhere, not
/// only cell centres) passes only free cells: every cell whose closed square the segment
/// touches lies inside the grid and is free.
///
/// Exact (an enumeration of the touched cells column by column, not sampling). A segment
/// through a cell corner touches all four cells there, so it never squeezes diagonally between
/// two blocked cells; one along a cell edge touches the cells on both sides. Touching is judged
/// with 1e-4 cells of slack, conservatively. For the 8-connected moves between cell centres
/// this agrees with [`OccupancyGrid::can_step`]. Non-finite points are never free.
pub fn segment_is_free(grid: &OccupancyGrid, a: Vec2, b: Vec2) -> bool {
    if !(a.is_finite() && b.is_finite() && grid.cell_m.is_finite() && grid.cell_m > 0.0) {
        return false;
    }
    let cell = f64::from(grid.cell_m);
    let to_grid = |p: Vec2| {
        (
            (f64::from(p.x) - f64::from(grid.origin.x)) / cell,
            (f64::from(p.y) - f64::from(grid.origin.y)) / cell,
        )
    };
    let (ax, ay) = to_grid(a);
    let (bx, by) = to_grid(b);
    let eps = TOUCH_EPS_CELLS;
    let (xmin, xmax) = (ax.min(bx), ax.max(bx));
    let (ymin, ymax) = (ay.min(by), ay.max(by));
    // The closed square [i, i + 1] touches [lo, hi] (with slack) for i in this range.
    let span = |lo: f64, hi: f64| ((lo - eps - 1.0).ceil(), (hi + eps).floor());
    let (i0, i1) = span(xmin, xmax);
    let (j0, j1) = span(ymin, ymax);
    if i0 < 0.0 || j0 < 0.0 || i1 >= grid.width as f64 || j1 >= grid.height as f64 {
        return false;
    }
    let dx = bx - ax;
    let y_at = |x: f64| {
        if dx.abs() < 1e-12 {
            ay
        } else {
            (ay + (x - ax) * (by - ay) / dx).clamp(ymin, ymax)
        }
    };
    for i in i0 as usize..=i1 as usize {
        // The part of the segment over column i (widened by the slack).
        let (y0, y1) = if dx.abs() < 1e-12 {
            (ymin, ymax)
        } else {
            let xa = (i as f64 - eps).max(xmin);
            let xb = (i as f64 + 1.0 + eps).min(xmax);
            let (p, q) = (y_at(xa), y_at(xb));
            (p.min(q), p.max(q))
        };
        let (r0, r1) = span(y0, y1);
        let (r0, r1) = (r0.max(j0) as usize, r1.min(j1) as usize);
        if (r0..=r1).any(|j| !grid.is_free((i, j))) {
            return false;
        }
    }
    true
}

/// Greedy shortcutting: from each kept item, jump to the farthest later item that `connects`
/// to it (the next item when none does). Keeps the first and last items.
fn shortcut<T: Copy>(items: &[T], connects: impl Fn(T, T) -> bool) -> Vec<T> {
    let Some(&first) = items.first() else {
        return Vec::new();
    };
    let mut out = vec![first];
    let mut i = 0;
    while i + 1 < items.len() {
        let mut j = items.len() - 1;
        while j > i + 1 && !connects(items[i], items[j]) {
            j -= 1;
        }
        out.push(items[j]);
        i = j;
    }
    out
}

/// Shortcuts a cell path: from each kept waypoint, jump to the farthest later waypoint still in
/// line of sight (the paper's smoothing). Keeps the first and last cells.
pub fn smooth_path(grid: &OccupancyGrid, path: &[Cell]) -> Vec<Cell> {
    shortcut(path, |a, b| line_of_sight(grid, a, b))
}

/// Shortcuts a path of points: from each kept point, jump to the farthest later point that
/// [`segment_is_free`] connects to it on `grid` (the next point when none does). Keeps the
/// first and last points.
pub fn shortcut_points(grid: &OccupancyGrid, points: &[Vec2]) -> Vec<Vec2> {
    shortcut(points, |a, b| segment_is_free(grid, a, b))
}

/// A path of points pulled taut on `grid`: shortcut by [`shortcut_points`], then each corner
/// cut as deep as a free segment allows (the corner `w` between `a` and `c` becomes
/// `w + s (a - w) / |a - w|` and `w + s (c - w) / |c - w|` for the largest free `s` up to half
/// the shorter edge, found by bisection), shortcut again, for `rounds` rounds. Every segment
/// of the result lies on a segment of the input or is tested free, so it is never longer
/// than the shortcut path and crosses no cell the input's segments did not allow. Grid
/// paths cornering at cell centres lose the up to half a cell they keep off each corner.
pub fn taut_points(grid: &OccupancyGrid, points: &[Vec2], rounds: usize) -> Vec<Vec2> {
    let mut path = shortcut_points(grid, points);
    for _ in 0..rounds {
        if path.len() < 3 {
            break;
        }
        let mut out = vec![path[0]];
        let mut cut_any = false;
        for i in 1..path.len() - 1 {
            // `a` is the last point kept (a cut of the previous corner lies on the edge a-w).
            let (a, w, c) = (out[out.len() - 1], path[i], path[i + 1]);
            let (to_a, to_c) = (a - w, c - w);
            let (la, lc) = (to_a.length(), to_c.length());
            let limit = 0.5 * la.min(lc);
            if limit.is_nan() || limit <= 1e-4 {
                out.push(w);
                continue;
            }
            let (ua, uc) = (to_a / la, to_c / lc);
            let free = |s: f32| segment_is_free(grid, w + ua * s, w + uc * s);
            let (mut lo, mut hi) = (0.0f32, limit);
            if free(hi) {
                lo = hi;
            } else {
                for _ in 0..12 {
                    let mid = 0.5 * (lo + hi);
                    if free(mid) {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
            }
            if lo > 1e-3 {
                out.push(w + ua * lo);
                out.push(w + uc * lo);
                cut_any = true;
            } else {
                out.push(w);
            }
        }
        out.push(path[path.len() - 1]);
        path = shortcut_points(grid, &out);
        if !cut_any {
            break;
        }
    }
    path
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
    fn segments_between_arbitrary_points_touch_only_free_cells() {
        // Cells of 0.5 m from (-1, -1); blocked: (4, 4) and the pair (2, 6), (3, 7).
        let mut g = Grid2::filled(Vec2::new(-1.0, -1.0), 0.5, 10, 10, false);
        for c in [(4, 4), (2, 6), (3, 7)] {
            *g.get_mut(c).unwrap() = true;
        }
        let world = |x: f32, y: f32| Vec2::new(-1.0 + 0.5 * x, -1.0 + 0.5 * y); // cell units
        assert!(segment_is_free(&g, world(0.2, 0.3), world(9.7, 0.9)));
        assert!(segment_is_free(&g, world(1.3, 1.3), world(1.3, 1.3)));
        // Through the blocked cell, and clipping only a sliver of its corner.
        assert!(!segment_is_free(&g, world(3.5, 4.5), world(5.5, 4.5)));
        assert!(!segment_is_free(&g, world(3.5, 4.7), world(4.7, 3.5)));
        assert!(segment_is_free(&g, world(3.3, 4.5), world(4.5, 3.3)));
        assert!(segment_is_free(&g, world(3.0, 5.1), world(4.2, 6.0)));
        // Diagonal squeeze through the corner (3, 7) between the two blocked cells: refused,
        // as `can_step` refuses the diagonal move (2, 7) -> (3, 6); slightly off the corner it
        // enters a blocked cell anyway.
        assert!(!g.can_step((2, 7), (3, 6)));
        assert!(!segment_is_free(&g, world(2.5, 7.5), world(3.5, 6.5)));
        assert!(!segment_is_free(&g, world(2.5, 7.5), world(3.5, 6.55)));
        assert!(segment_is_free(&g, world(2.5, 7.5), world(2.5, 8.5)));
        // Along a cell edge next to a blocked cell, and leaving the grid.
        assert!(!segment_is_free(&g, world(4.2, 5.0), world(4.8, 5.0)));
        assert!(segment_is_free(&g, world(4.2, 5.05), world(4.8, 5.05)));
        assert!(!segment_is_free(&g, world(9.5, 9.5), world(10.5, 9.5)));
        assert!(!segment_is_free(
            &g,
            world(0.5, 0.5),
            Vec2::new(f32::NAN, 0.0)
        ));
        // Agrees with `can_step` on every move between cell centres.
        for y in 0..10 {
            for x in 0..10 {
                for (n, _) in g.neighbours8((x, y)) {
                    if g.is_free((x, y)) {
                        assert_eq!(
                            segment_is_free(&g, g.cell_center((x, y)), g.cell_center(n)),
                            g.can_step((x, y), n),
                            "{:?} -> {n:?}",
                            (x, y)
                        );
                    }
                }
            }
        }
        // Sound against dense sampling on many pseudo-random segments: whenever a sample lies
        // in a blocked cell (or outside), the segment is not free.
        let mut state = 12345u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 33) as f32 / (1u64 << 31) as f32) * 10.4 - 0.2
        };
        let mut blocked = 0;
        for _ in 0..2000 {
            let (a, b) = (world(next(), next()), world(next(), next()));
            let hits = (0..=2000).any(|k| {
                let p = a + (b - a) * (k as f32 / 2000.0);
                g.cell_at(p).is_none_or(|c| !g.is_free(c))
            });
            if hits {
                blocked += 1;
                assert!(!segment_is_free(&g, a, b), "{a:?} -> {b:?}");
            }
        }
        assert!(blocked > 100, "{blocked} blocked segments sampled");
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

    #[test]
    fn taut_paths_cut_corners_on_free_cells_only() {
        // 0.1 m cells; a wall block occupies x in [1.0, 2.0), y in [0.0, 1.0).
        let mut g = Grid2::filled(Vec2::ZERO, 0.1, 40, 30, false);
        for x in 10..20 {
            for y in 0..10 {
                *g.get_mut((x, y)).unwrap() = true;
            }
        }
        // Round the block's top corners through cell centres, half a cell off the wall.
        let path = [
            Vec2::new(0.55, 0.55),
            Vec2::new(0.95, 1.05),
            Vec2::new(2.05, 1.05),
            Vec2::new(2.45, 0.55),
        ];
        let length = |p: &[Vec2]| p.windows(2).map(|w| (w[1] - w[0]).length()).sum::<f32>();
        let shortcut = shortcut_points(&g, &path);
        let taut = taut_points(&g, &path, 4);
        assert!(length(&taut) < length(&shortcut) - 0.01, "{taut:?}");
        assert_eq!(taut.first(), path.first());
        assert_eq!(taut.last(), path.last());
        for w in taut.windows(2) {
            assert!(segment_is_free(&g, w[0], w[1]), "{w:?}");
        }
        // It never goes below the wall's top (y = 1.0) between the corners.
        assert!(taut.iter().all(|p| p.y >= 0.5), "{taut:?}");
        assert_eq!(
            taut_points(&g, &path[..2], 4),
            shortcut_points(&g, &path[..2])
        );
    }
}
