//! The AVX2 [`Kernel`]: the portable kernel's arithmetic written with AVX2 intrinsics, a packet's
//! [`LANES`] rays as four 8-lane rows (one tile row each).
//!
//! The compiler's vectorisation of the portable loops spills and shuffles (the per-lane entry
//! select and the reduction over 32 lanes cost more than the slab test itself); here every value
//! stays a row until one horizontal reduction per box. Same IEEE operations in the same order as
//! [`Portable`](super::Portable): `vminps(a, b)` is `if a < b { a } else { b }`, comparisons are
//! ordered (false on NaN), and no multiply-add is fused.

use std::arch::x86_64::*;

use super::{Kernel, LANES, Node, Packet, Tri};

/// Rays per row (one AVX register).
const ROW: usize = 8;
/// Rows per packet.
const ROWS: usize = LANES / ROW;

/// The AVX2 + FMA kernel (FMA only for the dispatch: no operation here is fused).
pub(super) struct Avx2;

/// Row `r` of a lane array.
#[inline(always)]
unsafe fn row(x: &[f32; LANES], r: usize) -> __m256 {
    // SAFETY: `r < ROWS`, so lanes `ROW * r..ROW * (r + 1)` are inside `x`.
    unsafe { _mm256_loadu_ps(x.as_ptr().add(ROW * r)) }
}

/// Stores row `r` of a lane array.
#[inline(always)]
unsafe fn set_row(x: &mut [f32; LANES], r: usize, v: __m256) {
    // SAFETY: as [`row`].
    unsafe { _mm256_storeu_ps(x.as_mut_ptr().add(ROW * r), v) }
}

/// The least of the 8 lanes of `v`.
#[inline]
#[target_feature(enable = "avx2,fma")]
fn hmin(v: __m256) -> f32 {
    let m = _mm_min_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps::<1>(v));
    let m = _mm_min_ps(m, _mm_movehl_ps(m, m));
    let m = _mm_min_ss(m, _mm_shuffle_ps::<0b01>(m, m));
    _mm_cvtss_f32(m)
}

/// The greatest of the 8 lanes of `v`.
#[inline]
#[target_feature(enable = "avx2,fma")]
fn hmax(v: __m256) -> f32 {
    let m = _mm_max_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps::<1>(v));
    let m = _mm_max_ps(m, _mm_movehl_ps(m, m));
    let m = _mm_max_ss(m, _mm_shuffle_ps::<0b01>(m, m));
    _mm_cvtss_f32(m)
}

impl Kernel for Avx2 {
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn hit_box(n: &Node, p: &Packet) -> (bool, f32) {
        let lo: [__m256; 3] = std::array::from_fn(|a| _mm256_set1_ps(n.min[a] - p.origin[a]));
        let hi: [__m256; 3] = std::array::from_fn(|a| _mm256_set1_ps(n.max[a] - p.origin[a]));
        let inf = _mm256_set1_ps(f32::INFINITY);
        let mut near = inf;
        for r in 0..ROWS {
            let mut tmin = _mm256_setzero_ps();
            // SAFETY: `r < ROWS`.
            let mut tmax = unsafe { row(&p.t, r) };
            for a in 0..3 {
                // SAFETY: `r < ROWS`.
                let inv = unsafe { row(&p.inv[a], r) };
                let t0 = _mm256_mul_ps(lo[a], inv);
                let t1 = _mm256_mul_ps(hi[a], inv);
                tmin = _mm256_max_ps(tmin, _mm256_min_ps(t0, t1));
                tmax = _mm256_min_ps(tmax, _mm256_max_ps(t0, t1));
            }
            let hit = _mm256_cmp_ps::<_CMP_LE_OQ>(tmin, tmax);
            near = _mm256_min_ps(near, _mm256_blendv_ps(inf, tmin, hit));
        }
        let near = hmin(near);
        (near < f32::INFINITY, near)
    }

    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn hit_tri(tri: &Tri, slot: u32, p: &mut Packet) {
        let c = [
            tri.v0[0] - p.origin[0],
            tri.v0[1] - p.origin[1],
            tri.v0[2] - p.origin[2],
        ];
        let ngc = _mm256_set1_ps(tri.ng[0] * c[0] + tri.ng[1] * c[1] + tri.ng[2] * c[2]);
        let cs = c.map(|x| _mm256_set1_ps(x));
        let ng = tri.ng.map(|x| _mm256_set1_ps(x));
        let e1 = tri.e1.map(|x| _mm256_set1_ps(x));
        let e2 = tri.e2.map(|x| _mm256_set1_ps(x));
        let (zero, one) = (_mm256_setzero_ps(), _mm256_set1_ps(1.0));
        let slot = _mm256_castsi256_ps(_mm256_set1_epi32(slot as i32));
        for r in 0..ROWS {
            // SAFETY (every row access below): `r < ROWS`.
            let (dx, dy, dz) = unsafe { (row(&p.dir[0], r), row(&p.dir[1], r), row(&p.dir[2], r)) };
            let rx = _mm256_sub_ps(_mm256_mul_ps(dy, cs[2]), _mm256_mul_ps(dz, cs[1]));
            let ry = _mm256_sub_ps(_mm256_mul_ps(dz, cs[0]), _mm256_mul_ps(dx, cs[2]));
            let rz = _mm256_sub_ps(_mm256_mul_ps(dx, cs[1]), _mm256_mul_ps(dy, cs[0]));
            let dot = |a: [__m256; 3], x: __m256, y: __m256, z: __m256| {
                _mm256_add_ps(
                    _mm256_add_ps(_mm256_mul_ps(a[0], x), _mm256_mul_ps(a[1], y)),
                    _mm256_mul_ps(a[2], z),
                )
            };
            let den = dot(ng, dx, dy, dz);
            let inv_det = _mm256_div_ps(one, den);
            let u = _mm256_mul_ps(dot_r(rx, ry, rz, e2), inv_det);
            let v = _mm256_mul_ps(dot_r(rx, ry, rz, e1), inv_det);
            let w = _mm256_sub_ps(_mm256_sub_ps(one, u), v);
            let t = _mm256_mul_ps(ngc, inv_det);
            let old_t = unsafe { row(&p.t, r) };
            let ok = _mm256_and_ps(
                _mm256_and_ps(
                    _mm256_and_ps(
                        _mm256_cmp_ps::<_CMP_GE_OQ>(u, zero),
                        _mm256_cmp_ps::<_CMP_GE_OQ>(v, zero),
                    ),
                    _mm256_and_ps(
                        _mm256_cmp_ps::<_CMP_GE_OQ>(w, zero),
                        _mm256_cmp_ps::<_CMP_GT_OQ>(t, zero),
                    ),
                ),
                _mm256_cmp_ps::<_CMP_LT_OQ>(t, old_t),
            );
            if _mm256_movemask_ps(ok) == 0 {
                continue;
            }
            unsafe {
                set_row(&mut p.t, r, _mm256_blendv_ps(old_t, t, ok));
                let old_u = row(&p.bary[0], r);
                set_row(&mut p.bary[0], r, _mm256_blendv_ps(old_u, u, ok));
                let old_v = row(&p.bary[1], r);
                set_row(&mut p.bary[1], r, _mm256_blendv_ps(old_v, v, ok));
                let slots = p.slot.as_mut_ptr().add(ROW * r).cast::<__m256i>();
                let old_slot = _mm256_castsi256_ps(_mm256_loadu_si256(slots));
                let new_slot = _mm256_blendv_ps(old_slot, slot, ok);
                _mm256_storeu_si256(slots, _mm256_castps_si256(new_slot));
            }
        }
    }

    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn far(p: &Packet) -> f32 {
        // SAFETY: rows 0..4 of a 32-lane array.
        let (a, b, c, d) = unsafe { (row(&p.t, 0), row(&p.t, 1), row(&p.t, 2), row(&p.t, 3)) };
        hmax(_mm256_max_ps(_mm256_max_ps(a, b), _mm256_max_ps(c, d)))
    }
}

/// `r . e` in the portable kernel's order: `(rx * e[0] + ry * e[1]) + rz * e[2]`.
#[inline]
#[target_feature(enable = "avx2,fma")]
fn dot_r(rx: __m256, ry: __m256, rz: __m256, e: [__m256; 3]) -> __m256 {
    _mm256_add_ps(
        _mm256_add_ps(_mm256_mul_ps(rx, e[0]), _mm256_mul_ps(ry, e[1])),
        _mm256_mul_ps(rz, e[2]),
    )
}
