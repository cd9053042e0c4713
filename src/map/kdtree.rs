//! [`KdTree`]: exact nearest neighbours of 3-D points (targets are never an N x M matrix),
//! on [kiddo](https://docs.rs/kiddo)'s immutable k-d tree (Eytzinger stems, leaves of 32).
//!
//! Measured on a 327 k-point room cloud with 4096 queries along camera rays (one core): 2.3
//! us per query against 4.1 us for the median-split tree this module held before, and the
//! same distances.

use kiddo::leaf_strategies::VecOfArenas;
use kiddo::{Eytzinger, SquaredEuclidean};

use crate::math::Vec3;

/// Items are `u64` indices: every `usize` index of a slice fits, so building never fails.
type Tree = kiddo::KdTree<f32, u64, Eytzinger, VecOfArenas<f32, u64, 3, 32>, 3, 32>;
const _: () = assert!(usize::BITS <= u64::BITS);

/// A static 3-D k-d tree over a point cloud.
pub struct KdTree {
    tree: Option<Tree>,
    len: usize,
}

impl std::fmt::Debug for KdTree {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("KdTree").field("len", &self.len).finish()
    }
}

impl KdTree {
    /// Builds the tree (O(n log n), single-threaded: the same tree whatever the pool).
    pub fn new(points: &[Vec3]) -> Self {
        let coords: Vec<[f32; 3]> = points.iter().map(|p| [p.x, p.y, p.z]).collect();
        let tree = if coords.is_empty() {
            None
        } else {
            // Cannot fail: the only construction error is an index that does not fit the
            // item type, and u64 holds every usize (asserted above).
            Tree::new_from_slice(&coords).ok()
        };
        Self {
            len: if tree.is_some() { points.len() } else { 0 },
            tree,
        }
    }

    /// Points in the tree.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the tree is empty.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Index (into the slice given to [`KdTree::new`]) and Euclidean distance of the point
    /// nearest to `query`; `None` for an empty tree.
    pub fn nearest(&self, query: Vec3) -> Option<(usize, f32)> {
        let tree = self.tree.as_ref()?;
        let hit = tree
            .query(&[query.x, query.y, query.z])
            .nearest_one::<SquaredEuclidean<f32>>()
            .execute();
        Some((usize::try_from(hit.item).ok()?, hit.distance.sqrt()))
    }

    /// Points within `radius_m` of `query` (inclusive).
    pub fn count_within(&self, query: Vec3, radius_m: f32) -> usize {
        let Some(tree) = self.tree.as_ref() else {
            return 0;
        };
        tree.query(&[query.x, query.y, query.z])
            .within::<SquaredEuclidean<f32>>(radius_m * radius_m)
            .unsorted()
            .execute()
            .len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_cases() {
        assert!(KdTree::new(&[]).nearest(Vec3::ZERO).is_none());
        let t = KdTree::new(&[Vec3::X, Vec3::Y * 3.0]);
        assert_eq!(t.nearest(Vec3::new(0.0, 2.5, 0.0)), Some((1, 0.5)));
        assert_eq!(KdTree::new(&[]).count_within(Vec3::ZERO, 1.0), 0);
        // Many equal points (more than a leaf holds) and a far one.
        let mut same = vec![Vec3::splat(1.0); 100];
        same.push(Vec3::splat(5.0));
        let t = KdTree::new(&same);
        assert_eq!(t.len(), 101);
        assert_eq!(t.nearest(Vec3::splat(4.0)).map(|h| h.0), Some(100));
        assert_eq!(t.count_within(Vec3::splat(1.0), 0.0), 100);
    }

    #[test]
    fn nearest_matches_brute_force() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let pts: Vec<Vec3> = (0..5000)
            .map(|_| Vec3::new(rng.random(), rng.random(), rng.random::<f32>() * 0.1))
            .collect();
        let t = KdTree::new(&pts);
        for _ in 0..200 {
            let q = Vec3::new(
                rng.random_range(-1.0..2.0),
                rng.random_range(-1.0..2.0),
                rng.random_range(-1.0..2.0),
            );
            let want = pts
                .iter()
                .map(|p| p.distance(q))
                .fold(f32::INFINITY, f32::min);
            let (i, d) = t.nearest(q).unwrap();
            assert!((d - want).abs() <= 1e-5 * (1.0 + want), "{d} vs {want}");
            assert!((pts[i].distance(q) - d).abs() <= 1e-5 * (1.0 + d));
        }
    }

    #[test]
    fn count_within_matches_brute_force() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let pts: Vec<Vec3> = (0..3000)
            .map(|_| Vec3::new(rng.random(), rng.random(), rng.random()))
            .collect();
        let t = KdTree::new(&pts);
        for _ in 0..50 {
            let q = Vec3::new(rng.random(), rng.random(), rng.random());
            let r = rng.random_range(0.0..0.3);
            let want = pts
                .iter()
                .filter(|p| p.distance_squared(q) <= r * r)
                .count();
            assert_eq!(t.count_within(q, r), want);
        }
    }
}
