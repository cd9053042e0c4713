//! A* and distance fields against brute force on random grids.

use rand::{Rng, SeedableRng};
use usanet::grid::{Grid2, OccupancyGrid, astar, distance_field, path_length_m, reachable_from};
use usanet::math::Vec2;

fn random_grid(seed: u64, w: usize, h: usize, density: f64) -> OccupancyGrid {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut g = Grid2::filled(Vec2::ZERO, 0.1, w, h, false);
    for o in &mut g.data {
        *o = rng.random_bool(density);
    }
    g
}

/// Bellman-Ford: relax every allowed move until nothing changes (obviously correct, slow).
fn brute_force(g: &OccupancyGrid, s: (usize, usize)) -> Vec<f32> {
    let mut d = vec![f32::INFINITY; g.data.len()];
    if !g.is_free(s) {
        return d;
    }
    d[g.index(s)] = 0.0;
    loop {
        let mut changed = false;
        for i in 0..g.data.len() {
            let c = g.cell_of_index(i);
            if !d[i].is_finite() {
                continue;
            }
            for (n, cost) in g.neighbours8(c) {
                if g.can_step(c, n) {
                    let j = g.index(n);
                    let nd = d[i] + cost * g.cell_m;
                    if nd + 1e-6 < d[j] {
                        d[j] = nd;
                        changed = true;
                    }
                }
            }
        }
        if !changed {
            return d;
        }
    }
}

#[test]
fn astar_is_optimal_against_brute_force() {
    let mut checked = 0;
    for seed in 0..60 {
        let g = random_grid(seed, 9, 7, 0.3);
        let start = (0, 0);
        if !g.is_free(start) {
            continue;
        }
        let truth = brute_force(&g, start);
        let field = distance_field(&g, &[start]);
        let reach = reachable_from(&g, start);
        for (i, &best) in truth.iter().enumerate() {
            let goal = g.cell_of_index(i);
            let path = astar(&g, start, goal);
            assert_eq!(
                path.is_some(),
                best.is_finite(),
                "seed {seed} goal {goal:?}"
            );
            assert_eq!(reach.data[i], best.is_finite());
            assert!((field.data[i] - best).abs() < 1e-4 || field.data[i] == best);
            if let Some(p) = path {
                assert_eq!(p.first(), Some(&start));
                assert_eq!(p.last(), Some(&goal));
                for w in p.windows(2) {
                    assert!(g.can_step(w[0], w[1]), "illegal move {:?}", w);
                }
                let len = path_length_m(g.cell_m, &p);
                assert!(
                    (len - best).abs() < 1e-4,
                    "seed {seed}: A* {len} vs optimum {}",
                    best
                );
                checked += 1;
            }
        }
    }
    assert!(
        checked > 500,
        "enough reachable goals were checked: {checked}"
    );
}

#[test]
fn blocked_endpoints_have_no_path() {
    let mut g = Grid2::filled(Vec2::ZERO, 0.1, 5, 5, false);
    *g.get_mut((2, 2)).unwrap() = true;
    assert!(astar(&g, (2, 2), (0, 0)).is_none());
    assert!(astar(&g, (0, 0), (2, 2)).is_none());
    assert!(astar(&g, (0, 0), (9, 9)).is_none(), "outside the grid");
    assert_eq!(astar(&g, (1, 1), (1, 1)), Some(vec![(1, 1)]));
}
