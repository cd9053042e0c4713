//! Packet traversal: coherent rays with a common origin (a [`TILE_W`] x [`TILE_H`] pixel tile of a
//! pinhole camera) traverse a binary BVH together, all lanes at once: plain loops over lane
//! arrays that the compiler vectorises, compiled for AVX-512 and for AVX2 + FMA and picked at
//! run time (portable code otherwise). Lane results are blended with bit masks, not branches.
//!
//! For primary camera rays this visits each node once per tile instead of once per pixel, which
//! is what makes the renderer faster than single-ray traversal (see `BENCHMARKS.md`).

use obvhs::bvh2::Bvh2;
use obvhs::rt_triangle::RtTriangle;

/// Packet tile width in pixels.
pub(crate) const TILE_W: usize = 8;
/// Packet tile height in pixels.
pub(crate) const TILE_H: usize = 4;
/// Rays per packet (lane `l` is pixel `(l % TILE_W, l / TILE_W)` of its tile).
pub(crate) const LANES: usize = TILE_W * TILE_H;

/// Traversal stack entries (trees deeper than this minus 2 are not flattened).
const STACK: usize = 128;

/// A flattened binary BVH node: `count == 0` is an inner node whose children are `first` and
/// `first + 1`; otherwise a leaf over triangles `first..first + count`.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(32))]
struct Node {
    min: [f32; 3],
    count: u32,
    max: [f32; 3],
    first: u32,
}

/// A triangle in the layout of [`RtTriangle`] (`e1 = v0 - v1`, `e2 = v2 - v0`,
/// `ng = e1 x e2`), as plain arrays.
#[derive(Clone, Copy, Debug, Default)]
struct Tri {
    v0: [f32; 3],
    e1: [f32; 3],
    e2: [f32; 3],
    ng: [f32; 3],
}

/// A BVH for packet traversal, sharing the primitive order of the BVH it was made from.
#[derive(Debug, Default)]
pub(crate) struct PacketBvh {
    nodes: Vec<Node>,
    tris: Vec<Tri>,
}

/// [`LANES`] rays sharing one origin, structure-of-arrays; `t` and `slot` hold the closest hit found
/// so far (`slot == u32::MAX`: none).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Packet {
    pub(crate) origin: [f32; 3],
    pub(crate) dir: [[f32; LANES]; 3],
    inv: [[f32; LANES]; 3],
    pub(crate) t: [f32; LANES],
    pub(crate) slot: [u32; LANES],
    /// Barycentric `(u, v)` of the closest hit (see [`super::RayHit::barycentric`]).
    pub(crate) bary: [[f32; LANES]; 2],
}

/// `min` without NaN handling (one `vminps`; the inputs here are never NaN).
#[inline(always)]
fn fmin(a: f32, b: f32) -> f32 {
    if a < b { a } else { b }
}

/// `max` without NaN handling.
#[inline(always)]
fn fmax(a: f32, b: f32) -> f32 {
    if a > b { a } else { b }
}

/// Tree reduction of the lanes with `op` (vectorises, unlike a sequential fold).
#[inline(always)]
fn reduce(mut x: [f32; LANES], op: impl Fn(f32, f32) -> f32) -> f32 {
    let mut w = LANES / 2;
    while w > 0 {
        for i in 0..w {
            x[i] = op(x[i], x[i + w]);
        }
        w /= 2;
    }
    x[0]
}

fn safe_inverse(x: f32) -> f32 {
    if x.abs() <= f32::EPSILON {
        if x.is_sign_negative() {
            -1.0 / f32::EPSILON
        } else {
            1.0 / f32::EPSILON
        }
    } else {
        1.0 / x
    }
}

impl Packet {
    /// A packet from a common origin and [`LANES`] directions, each ray unbounded.
    pub(crate) fn new(origin: [f32; 3], dir: [[f32; LANES]; 3]) -> Self {
        let mut inv = [[0.0; LANES]; 3];
        for a in 0..3 {
            for l in 0..LANES {
                inv[a][l] = safe_inverse(dir[a][l]);
            }
        }
        Self {
            origin,
            dir,
            inv,
            t: [f32::INFINITY; LANES],
            slot: [u32::MAX; LANES],
            bary: [[0.0; LANES]; 2],
        }
    }
}

impl PacketBvh {
    /// Flattens `bvh` (whose primitive slots index `triangles`); `None` when the tree is deeper
    /// than the fixed traversal stack allows.
    pub(crate) fn from_bvh2(bvh: &Bvh2, triangles: &[RtTriangle]) -> Option<Self> {
        if bvh.nodes.is_empty() {
            return Some(Self::default());
        }
        // Depth check: the traversal stack holds at most one entry per level plus one.
        let mut max_depth = 0usize;
        let mut todo = vec![(0usize, 0usize)];
        while let Some((i, d)) = todo.pop() {
            max_depth = max_depth.max(d);
            let n = bvh.nodes.get(i)?;
            if n.prim_count == 0 {
                let c = n.first_index as usize;
                if c + 1 >= bvh.nodes.len() || d > STACK {
                    return None;
                }
                todo.push((c, d + 1));
                todo.push((c + 1, d + 1));
            }
        }
        if max_depth + 2 > STACK {
            return None;
        }
        let nodes = bvh
            .nodes
            .iter()
            .map(|n| Node {
                min: n.aabb.min.to_array(),
                count: n.prim_count,
                max: n.aabb.max.to_array(),
                first: n.first_index,
            })
            .collect();
        let tris = triangles
            .iter()
            .map(|t| Tri {
                v0: t.v0.to_array(),
                e1: t.e1.to_array(),
                e2: t.e2.to_array(),
                ng: t.ng.to_array(),
            })
            .collect();
        Some(Self { nodes, tris })
    }

    /// Finds the closest hit of every lane of `p` (updating `p.t`, `p.slot`).
    pub(crate) fn traverse(&self, p: &mut Packet) {
        if self.nodes.is_empty() {
            return;
        }
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: the CPU supports AVX-512F (checked just above).
                unsafe { self.traverse_avx512(p) };
                return;
            }
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                // SAFETY: the CPU supports AVX2 and FMA (checked just above).
                unsafe { self.traverse_avx2(p) };
                return;
            }
        }
        self.traverse_impl(p);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
    unsafe fn traverse_avx512(&self, p: &mut Packet) {
        self.traverse_impl(p);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn traverse_avx2(&self, p: &mut Packet) {
        self.traverse_impl(p);
    }

    /// Entry distance of the packet into node `n`: `(any lane hits, min entry t over hitting lanes)`.
    #[inline(always)]
    fn hit_box(n: &Node, p: &Packet) -> (bool, f32) {
        let mut tmin = [0.0f32; LANES];
        let mut tmax = p.t;
        for a in 0..3 {
            let lo = n.min[a] - p.origin[a];
            let hi = n.max[a] - p.origin[a];
            for l in 0..LANES {
                let t0 = lo * p.inv[a][l];
                let t1 = hi * p.inv[a][l];
                tmin[l] = fmax(tmin[l], fmin(t0, t1));
                tmax[l] = fmin(tmax[l], fmax(t0, t1));
            }
        }
        let mut entry = [f32::INFINITY; LANES];
        for l in 0..LANES {
            entry[l] = if tmin[l] <= tmax[l] {
                tmin[l]
            } else {
                f32::INFINITY
            };
        }
        let near = reduce(entry, fmin);
        (near < f32::INFINITY, near)
    }

    #[inline(always)]
    fn hit_tri(tri: &Tri, slot: u32, p: &mut Packet) {
        let c = [
            tri.v0[0] - p.origin[0],
            tri.v0[1] - p.origin[1],
            tri.v0[2] - p.origin[2],
        ];
        let ngc = tri.ng[0] * c[0] + tri.ng[1] * c[1] + tri.ng[2] * c[2];
        for l in 0..LANES {
            let (dx, dy, dz) = (p.dir[0][l], p.dir[1][l], p.dir[2][l]);
            let rx = dy * c[2] - dz * c[1];
            let ry = dz * c[0] - dx * c[2];
            let rz = dx * c[1] - dy * c[0];
            let den = tri.ng[0] * dx + tri.ng[1] * dy + tri.ng[2] * dz;
            let inv_det = 1.0 / den;
            let u = (rx * tri.e2[0] + ry * tri.e2[1] + rz * tri.e2[2]) * inv_det;
            let v = (rx * tri.e1[0] + ry * tri.e1[1] + rz * tri.e1[2]) * inv_det;
            let w = 1.0 - u - v;
            let t = ngc * inv_det;
            let ok = (u >= 0.0) & (v >= 0.0) & (w >= 0.0) & (t > 0.0) & (t < p.t[l]);
            // Branch-free blends by bit masks: an `if` here becomes masked stores, which are
            // slow on some CPUs.
            let keep = (ok as u32).wrapping_sub(1); // all ones when the old hit stays
            let take = !keep;
            let blend = |new: f32, old: f32| {
                f32::from_bits((new.to_bits() & take) | (old.to_bits() & keep))
            };
            p.t[l] = blend(t, p.t[l]);
            p.slot[l] = (slot & take) | (p.slot[l] & keep);
            p.bary[0][l] = blend(u, p.bary[0][l]);
            p.bary[1][l] = blend(v, p.bary[1][l]);
        }
    }

    #[inline(always)]
    fn far(p: &Packet) -> f32 {
        reduce(p.t, fmax)
    }

    #[inline(always)]
    fn traverse_impl(&self, p: &mut Packet) {
        let nodes = &self.nodes;
        let (hit, near) = Self::hit_box(&nodes[0], p);
        if !hit {
            return;
        }
        let mut stack = [(0u32, 0.0f32); STACK];
        stack[0] = (0, near);
        let mut sp = 1usize;
        // The farthest closest hit over the lanes: only leaves change it.
        let mut far = Self::far(p);
        while sp > 0 {
            sp -= 1;
            let (ni, tnear) = stack[sp];
            if tnear > far {
                continue;
            }
            let node = &nodes[ni as usize];
            if node.count > 0 {
                let first = node.first as usize;
                for (k, tri) in self.tris[first..first + node.count as usize]
                    .iter()
                    .enumerate()
                {
                    Self::hit_tri(tri, (first + k) as u32, p);
                }
                far = Self::far(p);
                continue;
            }
            let l = node.first;
            let (hl, tl) = Self::hit_box(&nodes[l as usize], p);
            let (hr, tr) = Self::hit_box(&nodes[l as usize + 1], p);
            // Push the far child first so that the near one is popped next.
            let (a, ta, ha, b, tb, hb) = if tl <= tr {
                (l + 1, tr, hr, l, tl, hl)
            } else {
                (l, tl, hl, l + 1, tr, hr)
            };
            if ha {
                stack[sp] = (a, ta);
                sp += 1;
            }
            if hb {
                stack[sp] = (b, tb);
                sp += 1;
            }
        }
    }
}
