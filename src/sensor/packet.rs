//! Packet traversal: coherent rays with a common origin (a [`TILE_W`] x [`TILE_H`] pixel tile of a
//! pinhole camera) traverse a binary BVH together, all lanes at once. The per-node and
//! per-triangle work is a [`Kernel`]: AVX2 intrinsics (`packet/avx2.rs`) where the CPU has AVX2
//! and FMA, plain loops over lane arrays otherwise (compiled for AVX-512 where the CPU has it);
//! every kernel computes the same bits. Lane results are blended with bit masks, not branches.
//!
//! For primary camera rays this visits each node once per tile instead of once per pixel, which
//! is what makes the renderer faster than single-ray traversal. A node's two children share a
//! cache line ([`Pair`]), and boxes that no lane can hit are rejected from the packet's bounds
//! before the per-lane test (see `BENCHMARKS.md`, "Environment throughput, session of
//! 2026-12-18").

#[cfg(target_arch = "x86_64")]
mod avx2;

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

/// A node of the flattened binary BVH, as its parent stores it: the node's box, and either
/// `count == 0` (an inner node whose two children are the [`Pair`] `first`) or a leaf over
/// triangles `first..first + count`.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C)]
struct Node {
    min: [f32; 3],
    count: u32,
    max: [f32; 3],
    first: u32,
}

/// The two children of an inner node on one 64-byte cache line: testing a popped node's children
/// is one memory access, and the popped node itself is never read (its `first` and `count` came
/// with it on the traversal stack).
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(64))]
struct Pair([Node; 2]);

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
    /// The root's box and content (`None`: no triangles).
    root: Option<Node>,
    /// Children of every inner node, in depth-first order of their parents.
    pairs: Vec<Pair>,
    tris: Vec<Tri>,
}

/// A traversal stack entry: a node's `first` and `count` (see [`Node`]) and the packet's entry
/// distance into its box.
#[derive(Clone, Copy, Debug, Default)]
struct Entry {
    first: u32,
    count: u32,
    tnear: f32,
}

/// [`LANES`] rays sharing one origin, structure-of-arrays; `t` and `slot` hold the closest hit found
/// so far (`slot == u32::MAX`: none).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Packet {
    pub(crate) origin: [f32; 3],
    pub(crate) dir: [[f32; LANES]; 3],
    inv: [[f32; LANES]; 3],
    /// Per axis, the least and the greatest of `inv` over the lanes (the packet's bounds for
    /// [`PacketBvh::misses_all`]).
    inv_lo: [f32; 3],
    inv_hi: [f32; 3],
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

/// Whether this CPU has AVX2 and FMA (the AVX2 code paths; detected once, then cached).
#[cfg(target_arch = "x86_64")]
#[inline]
pub(crate) fn has_avx2_fma() -> bool {
    std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
}

/// `1 / x`, or `±1 / EPSILON` (the sign of `x`) where `|x| <= EPSILON`; a select, not a
/// branch, so that a packet's reciprocals vectorise.
#[inline(always)]
fn safe_inverse(x: f32) -> f32 {
    let small = (1.0 / f32::EPSILON).copysign(x);
    let inv = 1.0 / x;
    if x.abs() <= f32::EPSILON { small } else { inv }
}

impl Packet {
    /// A packet from a common origin and [`LANES`] directions, each ray unbounded.
    #[inline(always)]
    pub(crate) fn new(origin: [f32; 3], dir: [[f32; LANES]; 3]) -> Self {
        let mut inv = [[0.0; LANES]; 3];
        for a in 0..3 {
            for l in 0..LANES {
                inv[a][l] = safe_inverse(dir[a][l]);
            }
        }
        let inv_lo = inv.map(|axis| reduce(axis, fmin));
        let inv_hi = inv.map(|axis| reduce(axis, fmax));
        Self {
            origin,
            dir,
            inv,
            inv_lo,
            inv_hi,
            t: [f32::INFINITY; LANES],
            slot: [u32::MAX; LANES],
            bary: [[0.0; LANES]; 2],
        }
    }
}

/// The per-node and per-triangle work of the packet traversal, for one instruction set. Every
/// kernel computes the same values, bit for bit (the same IEEE operations in the same order), so
/// that the image does not depend on the CPU.
trait Kernel {
    /// Entry distance of the packet into node `n`: `(any lane hits, min entry t over hitting
    /// lanes)`.
    ///
    /// # Safety
    /// The CPU has the kernel's instruction set.
    unsafe fn hit_box(n: &Node, p: &Packet) -> (bool, f32);
    /// Records `tri` (BVH slot `slot`) as the closest hit of every lane whose ray hits it before
    /// its closest hit so far.
    ///
    /// # Safety
    /// As [`Kernel::hit_box`].
    unsafe fn hit_tri(tri: &Tri, slot: u32, p: &mut Packet);
    /// The farthest closest hit over the lanes.
    ///
    /// # Safety
    /// As [`Kernel::hit_box`].
    unsafe fn far(p: &Packet) -> f32;
}

/// Plain loops over the lanes, vectorised by the compiler for whatever the caller enables.
struct Portable;

impl Kernel for Portable {
    #[inline(always)]
    unsafe fn hit_box(n: &Node, p: &Packet) -> (bool, f32) {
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
    unsafe fn hit_tri(tri: &Tri, slot: u32, p: &mut Packet) {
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
    unsafe fn far(p: &Packet) -> f32 {
        reduce(p.t, fmax)
    }
}

impl PacketBvh {
    /// Flattens `bvh` (whose primitive slots index `triangles`); `None` when the tree is deeper
    /// than the fixed traversal stack allows.
    pub(crate) fn from_bvh2(bvh: &Bvh2, triangles: &[RtTriangle]) -> Option<Self> {
        if bvh.nodes.is_empty() {
            return Some(Self::default());
        }
        // Renumber depth-first (a node's children pair next to its own), checking the depth:
        // the traversal stack holds at most one entry per level plus one.
        let record = |i: usize| -> Option<Node> {
            let n = bvh.nodes.get(i)?;
            Some(Node {
                min: n.aabb.min.to_array(),
                count: n.prim_count,
                max: n.aabb.max.to_array(),
                first: n.first_index,
            })
        };
        let root = record(0)?;
        let mut pairs: Vec<Pair> = Vec::with_capacity(bvh.nodes.len() / 2);
        // (obvhs index of an inner node, depth, where its renumbered record is).
        enum Slot {
            Root,
            Child(usize, usize),
        }
        let mut root_out = root;
        let mut todo = vec![(0usize, 0usize, Slot::Root)];
        while let Some((i, depth, slot)) = todo.pop() {
            let node = record(i)?;
            if node.count > 0 {
                continue;
            }
            if depth + 3 > STACK {
                return None;
            }
            let c = node.first as usize;
            let pair = Pair([record(c)?, record(c + 1)?]);
            let k = u32::try_from(pairs.len()).ok()?;
            pairs.push(pair);
            match slot {
                Slot::Root => root_out.first = k,
                Slot::Child(p, side) => pairs[p].0[side].first = k,
            }
            // Right pushed first: the left subtree is numbered next.
            todo.push((c + 1, depth + 1, Slot::Child(k as usize, 1)));
            todo.push((c, depth + 1, Slot::Child(k as usize, 0)));
        }
        let tris = triangles
            .iter()
            .map(|t| Tri {
                v0: t.v0.to_array(),
                e1: t.e1.to_array(),
                e2: t.e2.to_array(),
                ng: t.ng.to_array(),
            })
            .collect();
        Some(Self {
            root: Some(root_out),
            pairs,
            tris,
        })
    }

    /// Finds the closest hit of every lane of `p` (updating `p.t`, `p.slot`).
    pub(crate) fn traverse(&self, p: &mut Packet) {
        if self.root.is_none() {
            return;
        }
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: the CPU supports AVX-512F (checked just above).
                unsafe { self.traverse_avx512(p) };
                return;
            }
            if has_avx2_fma() {
                // SAFETY: the CPU supports AVX2 and FMA (checked just above).
                unsafe { self.traverse_avx2(p) };
                return;
            }
        }
        // SAFETY: the portable kernel runs on any CPU.
        unsafe { self.traverse_with::<Portable>(p) };
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
    unsafe fn traverse_avx512(&self, p: &mut Packet) {
        // SAFETY: the portable kernel runs on any CPU.
        unsafe { self.traverse_with::<Portable>(p) };
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn traverse_avx2(&self, p: &mut Packet) {
        // SAFETY: the caller checked AVX2 and FMA.
        unsafe { self.traverse_with::<avx2::Avx2>(p) };
    }

    /// Whether no lane of `p` can hit node `n`, from the packet's bounds alone (interval
    /// arithmetic: a few scalar operations instead of [`LANES`] slab tests). `far` is at least
    /// every lane's `t`.
    ///
    /// Conservative in floating point, not only in real numbers: rounding is monotone, so each
    /// lane's `lo * inv` lies between `lo * inv_lo` and `lo * inv_hi`, and each lane's slab
    /// interval of [`PacketBvh::hit_box`] within the bounds' one. When this returns `true`,
    /// `hit_box` would find no lane hitting; when `false`, `hit_box` decides. The traversal is
    /// therefore exactly the one without this test.
    #[inline(always)]
    fn misses_all(n: &Node, p: &Packet, far: f32) -> bool {
        let mut tmin = 0.0f32;
        let mut tmax = far;
        for a in 0..3 {
            let lo = n.min[a] - p.origin[a];
            let hi = n.max[a] - p.origin[a];
            let (l0, l1) = (lo * p.inv_lo[a], lo * p.inv_hi[a]);
            let (h0, h1) = (hi * p.inv_lo[a], hi * p.inv_hi[a]);
            tmin = fmax(tmin, fmin(fmin(l0, l1), fmin(h0, h1)));
            tmax = fmin(tmax, fmax(fmax(l0, l1), fmax(h0, h1)));
        }
        tmin > tmax
    }

    /// [`Kernel::hit_box`] after the cheap [`PacketBvh::misses_all`] rejection.
    ///
    /// # Safety
    /// The CPU has `K`'s instruction set.
    #[inline(always)]
    unsafe fn hit_box_bounded<K: Kernel>(n: &Node, p: &Packet, far: f32) -> (bool, f32) {
        if Self::misses_all(n, p, far) {
            (false, f32::INFINITY)
        } else {
            // SAFETY: as this function's.
            unsafe { K::hit_box(n, p) }
        }
    }

    /// The traversal with kernel `K`: the nearer child first, nodes farther than every lane's
    /// closest hit skipped.
    ///
    /// # Safety
    /// The CPU has `K`'s instruction set.
    #[inline(always)]
    unsafe fn traverse_with<K: Kernel>(&self, p: &mut Packet) {
        let Some(root) = &self.root else {
            return;
        };
        // SAFETY (this and every kernel call below): as this function's.
        let (hit, near) = unsafe { K::hit_box(root, p) };
        if !hit {
            return;
        }
        let mut stack = [Entry::default(); STACK];
        stack[0] = Entry {
            first: root.first,
            count: root.count,
            tnear: near,
        };
        let mut sp = 1usize;
        // The farthest closest hit over the lanes: only leaves change it.
        let mut far = unsafe { K::far(p) };
        while sp > 0 {
            sp -= 1;
            let Entry {
                first,
                count,
                tnear,
            } = stack[sp];
            if tnear > far {
                continue;
            }
            if count > 0 {
                let first = first as usize;
                for (k, tri) in self.tris[first..first + count as usize].iter().enumerate() {
                    unsafe { K::hit_tri(tri, (first + k) as u32, p) };
                }
                far = unsafe { K::far(p) };
                continue;
            }
            let [left, right] = &self.pairs[first as usize].0;
            let (hl, tl) = unsafe { Self::hit_box_bounded::<K>(left, p, far) };
            let (hr, tr) = unsafe { Self::hit_box_bounded::<K>(right, p, far) };
            // Push the far child first so that the near one is popped next.
            let (a, ta, ha, b, tb, hb) = if tl <= tr {
                (right, tr, hr, left, tl, hl)
            } else {
                (left, tl, hl, right, tr, hr)
            };
            if ha {
                stack[sp] = Entry {
                    first: a.first,
                    count: a.count,
                    tnear: ta,
                };
                sp += 1;
            }
            if hb {
                stack[sp] = Entry {
                    first: b.first,
                    count: b.count,
                    tnear: tb,
                };
                sp += 1;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use obvhs::{BvhBuildParams, triangle::Triangle};
    use parry3d::glamx::glam::Vec3A;
    use rand::{Rng, SeedableRng};

    /// A packet BVH over `n` random triangles in the unit cube (some of them on shared planes).
    fn random_bvh(n: usize, seed: u64) -> PacketBvh {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut tris = Vec::new();
        for i in 0..n {
            let c = Vec3A::new(rng.random(), rng.random(), rng.random());
            let mut corner =
                || c + 0.3 * (Vec3A::new(rng.random(), rng.random(), rng.random()) - 0.5);
            let (mut a, mut b, mut d) = (corner(), corner(), corner());
            if i % 5 == 0 {
                // Axis-aligned triangles: boxes of zero extent on one axis.
                (a.z, b.z, d.z) = (c.z, c.z, c.z);
            }
            tris.push(Triangle {
                v0: a,
                v1: b,
                v2: d,
            });
        }
        let mut unused = std::time::Duration::ZERO;
        let bvh = obvhs::bvh2::builder::build_bvh2_from_tris(
            &tris,
            BvhBuildParams::medium_build(),
            &mut unused,
        );
        let ordered: Vec<RtTriangle> = bvh
            .primitive_indices
            .iter()
            .map(|&i| RtTriangle::from(&tris[i as usize]))
            .collect();
        PacketBvh::from_bvh2(&bvh, &ordered).expect("shallow tree")
    }

    /// Packets from random origins: camera-like tiles, scattered directions, and directions
    /// with zero and negative-zero components.
    fn packets(seed: u64) -> Vec<Packet> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut out = Vec::new();
        for k in 0..300 {
            let origin = [0, 1, 2].map(|_| rng.random_range(-0.5f32..1.5));
            let mut dir = [[0.0f32; LANES]; 3];
            let base = [0, 1, 2].map(|_| rng.random_range(-1.0f32..1.0));
            for l in 0..LANES {
                let d = match k % 3 {
                    0 => {
                        let (u, v) = ((l % TILE_W) as f32, (l / TILE_W) as f32);
                        [base[0] + 0.01 * u, base[1] + 0.01 * v, base[2]]
                    }
                    1 => [0, 1, 2].map(|_| rng.random_range(-1.0f32..1.0)),
                    _ => [
                        base[0],
                        if l % 2 == 0 { 0.0 } else { -0.0 },
                        base[2] * (l as f32),
                    ],
                };
                for (axis, x) in dir.iter_mut().zip(d) {
                    axis[l] = x;
                }
            }
            out.push(Packet::new(origin, dir));
        }
        out
    }

    #[test]
    #[cfg(target_arch = "x86_64")]
    fn avx2_kernel_equals_the_portable_one_bit_for_bit() {
        if !has_avx2_fma() {
            eprintln!("skipped: this CPU has no AVX2 + FMA");
            return;
        }
        for seed in 0..3 {
            let bvh = random_bvh(2000, seed);
            let mut hits = 0;
            for start in packets(seed + 10) {
                let (mut a, mut b) = (start, start);
                // SAFETY: the portable kernel runs anywhere; AVX2 + FMA were checked above.
                unsafe {
                    bvh.traverse_with::<Portable>(&mut a);
                    bvh.traverse_with::<avx2::Avx2>(&mut b);
                }
                assert_eq!(a.slot, b.slot);
                assert_eq!(a.t.map(f32::to_bits), b.t.map(f32::to_bits));
                assert_eq!(
                    a.bary.map(|x| x.map(f32::to_bits)),
                    b.bary.map(|x| x.map(f32::to_bits))
                );
                hits += a.slot.iter().filter(|&&s| s != u32::MAX).count();
            }
            assert!(hits > 1000, "too few hits to compare: {hits}");
        }
    }

    #[test]
    fn bounds_rejection_never_rejects_a_box_a_lane_hits() {
        let bvh = random_bvh(500, 7);
        let mut rejected = 0;
        for p in packets(8) {
            for pair in &bvh.pairs {
                for n in &pair.0 {
                    // SAFETY: the portable kernel runs anywhere.
                    let (hit, _) = unsafe { Portable::hit_box(n, &p) };
                    if PacketBvh::misses_all(n, &p, f32::INFINITY) {
                        assert!(!hit, "a box a lane hits was rejected");
                        rejected += 1;
                    }
                }
            }
        }
        assert!(
            rejected > 1000,
            "the bounds test rejected only {rejected} boxes"
        );
    }
}
