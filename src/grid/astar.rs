//! A* on an 8-connected occupancy grid, and the Dijkstra distance field it is checked against.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use super::grid2::{Cell, Grid2, OccupancyGrid};

#[derive(Clone, Copy, PartialEq)]
struct Open {
    f: f32,
    g: f32,
    index: usize,
}

impl Eq for Open {}

impl Ord for Open {
    fn cmp(&self, other: &Self) -> Ordering {
        // Min-heap on f, then prefer larger g (deeper), then smaller index: deterministic.
        other
            .f
            .total_cmp(&self.f)
            .then(self.g.total_cmp(&other.g))
            .then(other.index.cmp(&self.index))
    }
}

impl PartialOrd for Open {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// Octile distance between cells, in cells: the exact 8-connected cost on an empty grid.
pub fn octile(a: Cell, b: Cell) -> f32 {
    let dx = a.0.abs_diff(b.0) as f32;
    let dy = a.1.abs_diff(b.1) as f32;
    dx.max(dy) + (std::f32::consts::SQRT_2 - 1.0) * dx.min(dy)
}

/// A shortest 8-connected path from `start` to `goal` through free cells (steps of 1 or √2
/// cells, no corner cutting), with the octile heuristic (admissible and consistent, so the path
/// is optimal). Returns the cells from `start` to `goal` inclusive, or `None` when either is
/// blocked or the goal is unreachable.
pub fn astar(grid: &OccupancyGrid, start: Cell, goal: Cell) -> Option<Vec<Cell>> {
    search(grid, None, start, goal)
}

/// [`astar`] with a cost per cell: a step between two cells costs its length times the mean
/// of their `weights` (one per cell, each at least 1, so the octile heuristic stays
/// admissible and the path is the cheapest). `None` also when `weights` does not have one
/// value per cell.
pub fn astar_weighted(
    grid: &OccupancyGrid,
    weights: &[f32],
    start: Cell,
    goal: Cell,
) -> Option<Vec<Cell>> {
    if weights.len() != grid.data.len() {
        return None;
    }
    search(grid, Some(weights), start, goal)
}

fn search(
    grid: &OccupancyGrid,
    weights: Option<&[f32]>,
    start: Cell,
    goal: Cell,
) -> Option<Vec<Cell>> {
    if !grid.is_free(start) || !grid.is_free(goal) {
        return None;
    }
    let n = grid.width * grid.height;
    let mut g = vec![f32::INFINITY; n];
    let mut parent = vec![usize::MAX; n];
    let mut closed = vec![false; n];
    let s = grid.index(start);
    let t = grid.index(goal);
    g[s] = 0.0;
    let mut open = BinaryHeap::new();
    open.push(Open {
        f: octile(start, goal),
        g: 0.0,
        index: s,
    });
    while let Some(Open { index, g: gi, .. }) = open.pop() {
        if closed[index] {
            continue;
        }
        if index == t {
            let mut path = vec![goal];
            let mut i = t;
            while i != s {
                i = parent[i];
                path.push(grid.cell_of_index(i));
            }
            path.reverse();
            return Some(path);
        }
        closed[index] = true;
        let cell = grid.cell_of_index(index);
        for (next, cost) in grid.neighbours8(cell) {
            if !grid.can_step(cell, next) {
                continue;
            }
            let j = grid.index(next);
            let weight = weights.map_or(1.0, |w| 0.5 * (w[index] + w[j]).max(2.0));
            let ng = gi + cost * weight;
            if ng < g[j] {
                g[j] = ng;
                parent[j] = index;
                open.push(Open {
                    f: ng + octile(next, goal),
                    g: ng,
                    index: j,
                });
            }
        }
    }
    None
}

/// The geodesic distance (metres) from the nearest of `sources` to every cell through free
/// cells, with the same moves as [`astar`]; `f32::INFINITY` where unreachable or blocked.
pub fn distance_field(grid: &OccupancyGrid, sources: &[Cell]) -> Grid2<f32> {
    let mut dist = grid.map(|_, _| f32::INFINITY);
    let mut heap = BinaryHeap::new();
    for &s in sources {
        if grid.is_free(s) {
            let i = grid.index(s);
            dist.data[i] = 0.0;
            heap.push(Open {
                f: 0.0,
                g: 0.0,
                index: i,
            });
        }
    }
    while let Some(Open { f, index, .. }) = heap.pop() {
        if f > dist.data[index] {
            continue;
        }
        let cell = grid.cell_of_index(index);
        for (next, cost) in grid.neighbours8(cell) {
            if !grid.can_step(cell, next) {
                continue;
            }
            let j = grid.index(next);
            let nd = f + cost * grid.cell_m;
            if nd < dist.data[j] {
                dist.data[j] = nd;
                heap.push(Open {
                    f: nd,
                    g: 0.0,
                    index: j,
                });
            }
        }
    }
    dist
}

/// Length of a cell path in metres (sum of centre-to-centre distances).
pub fn path_length_m(grid_cell_m: f32, path: &[Cell]) -> f32 {
    path.windows(2).map(|w| octile(w[0], w[1])).sum::<f32>() * grid_cell_m
}
