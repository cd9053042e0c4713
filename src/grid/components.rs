//! Connected free regions of an occupancy grid.

use std::collections::VecDeque;

use super::grid2::{Cell, Grid2, OccupancyGrid};

/// The free cells reachable from `start` with [`OccupancyGrid::can_step`] moves (a flood fill);
/// `true` = reachable. All `false` when `start` is blocked.
pub fn reachable_from(grid: &OccupancyGrid, start: Cell) -> Grid2<bool> {
    let mut seen = grid.map(|_, _| false);
    if !grid.is_free(start) {
        return seen;
    }
    let mut queue = VecDeque::from([start]);
    if let Some(s) = seen.get_mut(start) {
        *s = true;
    }
    while let Some(c) = queue.pop_front() {
        for (n, _) in grid.neighbours8(c) {
            if grid.can_step(c, n) && seen.get(n) == Some(&false) {
                if let Some(s) = seen.get_mut(n) {
                    *s = true;
                }
                queue.push_back(n);
            }
        }
    }
    seen
}

/// The largest connected free region (ties: the one containing the lowest cell index).
pub fn largest_free_region(grid: &OccupancyGrid) -> Grid2<bool> {
    let mut label = grid.map(|_, _| usize::MAX);
    let mut best: Option<(usize, usize)> = None; // (size, label)
    let mut next = 0;
    for i in 0..grid.data.len() {
        let c = grid.cell_of_index(i);
        if !grid.is_free(c) || label.data[i] != usize::MAX {
            continue;
        }
        let region = reachable_from(grid, c);
        let mut size = 0;
        for (j, r) in region.data.iter().enumerate() {
            if *r {
                label.data[j] = next;
                size += 1;
            }
        }
        if best.is_none_or(|(s, _)| size > s) {
            best = Some((size, next));
        }
        next += 1;
    }
    label.map(|_, l| best.is_some_and(|(_, b)| *l == b))
}
