//! [`KdTree`]: exact nearest neighbours of 3-D points (targets are never an N x M matrix).

use crate::math::Vec3;

/// A static 3-D k-d tree over a point cloud (median splits, leaves of up to 8 points).
#[derive(Clone, Debug)]
pub struct KdTree {
    points: Vec<Vec3>,
    /// Original index of each (reordered) point.
    index: Vec<u32>,
    nodes: Vec<Node>,
}

#[derive(Clone, Copy, Debug)]
struct Node {
    /// Leaf: range `[start, end)` of `points`; inner: children at `left`, `left + 1`...
    start: u32,
    end: u32,
    /// Split axis (3 = leaf).
    axis: u8,
    split: f32,
    left: u32,
    right: u32,
}

const LEAF: usize = 8;

impl KdTree {
    /// Builds the tree (O(n log n)).
    pub fn new(points: &[Vec3]) -> Self {
        let mut order: Vec<u32> = (0..points.len() as u32).collect();
        let nodes = if points.is_empty() {
            Vec::new()
        } else {
            build(points, &mut order, 0)
        };
        Self {
            points: order.iter().map(|&i| points[i as usize]).collect(),
            index: order,
            nodes,
        }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether the tree holds no points.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The nearest point to `query`: `(index in the input slice, distance in metres)`;
    /// `None` for an empty tree. Ties go to the point met first.
    pub fn nearest(&self, query: Vec3) -> Option<(usize, f32)> {
        if self.nodes.is_empty() {
            return None;
        }
        let mut best = (u32::MAX, f32::INFINITY);
        self.search(0, query, [0.0; 3], 0.0, &mut best);
        Some((self.index[best.0 as usize] as usize, best.1.sqrt()))
    }

    /// Number of points within `radius_m` of `query` (inclusive).
    pub fn count_within(&self, query: Vec3, radius_m: f32) -> usize {
        if self.nodes.is_empty() {
            return 0;
        }
        self.count(0, query, radius_m * radius_m)
    }

    fn count(&self, node: usize, q: Vec3, r2: f32) -> usize {
        let n = self.nodes[node];
        if n.axis == 3 {
            return (n.start..n.end)
                .filter(|&i| self.points[i as usize].distance_squared(q) <= r2)
                .count();
        }
        let diff = q[n.axis as usize] - n.split;
        let (near, far) = if diff < 0.0 {
            (n.left, n.right)
        } else {
            (n.right, n.left)
        };
        let mut c = self.count(near as usize, q, r2);
        if diff * diff <= r2 {
            c += self.count(far as usize, q, r2);
        }
        c
    }

    /// Visits `node`, whose region lies `offset[axis]` away from `q` along each axis (0 where
    /// `q` is inside the slab), i.e. at squared distance `dist2 = |offset|^2`: the far child
    /// is pruned against the full box distance, not only the split plane's.
    fn search(
        &self,
        node: usize,
        q: Vec3,
        mut offset: [f32; 3],
        dist2: f32,
        best: &mut (u32, f32),
    ) {
        let n = self.nodes[node];
        if n.axis == 3 {
            for i in n.start..n.end {
                let d = self.points[i as usize].distance_squared(q);
                if d < best.1 {
                    *best = (i, d);
                }
            }
            return;
        }
        let axis = n.axis as usize;
        let diff = q[axis] - n.split;
        let (near, far) = if diff < 0.0 {
            (n.left, n.right)
        } else {
            (n.right, n.left)
        };
        self.search(near as usize, q, offset, dist2, best);
        let old = offset[axis];
        let far_dist2 = dist2 - old * old + diff * diff;
        if far_dist2 < best.1 {
            offset[axis] = diff;
            self.search(far as usize, q, offset, far_dist2, best);
        }
    }
}

/// Subtrees at least this large build their two halves in parallel.
const PARALLEL_BUILD: usize = 8192;

/// Builds the subtree over `order` (whose points start at `offset` in the final order) as a
/// node list with its root first; child links are indices into that list. The split does not
/// depend on the thread count, so neither does the tree.
fn build(points: &[Vec3], order: &mut [u32], offset: u32) -> Vec<Node> {
    let mut root = Node {
        start: offset,
        end: offset + order.len() as u32,
        axis: 3,
        split: 0.0,
        left: 0,
        right: 0,
    };
    if order.len() <= LEAF {
        return vec![root];
    }
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for &i in order.iter() {
        lo = lo.min(points[i as usize]);
        hi = hi.max(points[i as usize]);
    }
    let ext = hi - lo;
    let axis = if ext.x >= ext.y && ext.x >= ext.z {
        0
    } else if ext.y >= ext.z {
        1
    } else {
        2
    };
    let mid = order.len() / 2;
    order.select_nth_unstable_by(mid, |&a, &b| {
        points[a as usize][axis]
            .total_cmp(&points[b as usize][axis])
            .then(a.cmp(&b))
    });
    let split = points[order[mid] as usize][axis];
    let big = order.len() >= PARALLEL_BUILD;
    let (l, r) = order.split_at_mut(mid);
    let (left, right) = if big {
        rayon::join(
            || build(points, l, offset),
            || build(points, r, offset + mid as u32),
        )
    } else {
        (
            build(points, l, offset),
            build(points, r, offset + mid as u32),
        )
    };
    root.axis = axis as u8;
    root.split = split;
    root.left = 1;
    root.right = 1 + left.len() as u32;
    let mut nodes = Vec::with_capacity(1 + left.len() + right.len());
    nodes.push(root);
    let shift = |n: &Node, by: u32| {
        let mut n = *n;
        if n.axis != 3 {
            n.left += by;
            n.right += by;
        }
        n
    };
    nodes.extend(left.iter().map(|n| shift(n, 1)));
    nodes.extend(right.iter().map(|n| shift(n, root.right)));
    nodes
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
