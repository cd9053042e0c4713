//! [`SurfaceTable`]: what the renderer needs to shade a hit, per BVH slot, gathered once per
//! scene so that a pixel costs one table lookup instead of a walk through the scene's objects,
//! meshes and materials, and a normalisation of the triangle's normal.

use crate::math::{Vec3, Vec4};
use crate::scene::Scene;

use super::caster::RayCaster;
use super::packet::LANES;

/// A mesh's shading data.
#[derive(Clone, Copy, Debug)]
pub(crate) struct MeshShading {
    /// The material's base colour.
    pub(crate) base_color: Vec4,
    /// The object's instance id.
    pub(crate) instance_id: u32,
    /// Whether the colour is the base colour alone (no vertex colours, no texture): the fast
    /// path. Otherwise the renderer interpolates per pixel.
    pub(crate) flat: bool,
}

/// One BVH slot: the triangle's unit normal (mesh winding) and its mesh's index in
/// [`SurfaceTable::meshes`].
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(16))]
pub(crate) struct SlotSurface {
    /// Unit geometric normal, `(b - a) x (c - a)` normalised (as [`RayCaster::face_normal`]).
    pub(crate) normal: [f32; 3],
    /// Index into [`SurfaceTable::meshes`].
    pub(crate) mesh: u32,
}

/// Shading data of every BVH slot of a [`RayCaster`] over a [`Scene`].
#[derive(Debug, Default)]
pub(crate) struct SurfaceTable {
    /// Per BVH slot.
    pub(crate) slots: Vec<SlotSurface>,
    /// Per mesh of the scene (objects, then their meshes, in order).
    pub(crate) meshes: Vec<MeshShading>,
}

impl SurfaceTable {
    /// Gathers the table of `caster` (built over `scene`).
    pub(crate) fn new(scene: &Scene, caster: &RayCaster) -> Self {
        let mut first_mesh = Vec::with_capacity(scene.objects.len());
        let mut meshes = Vec::new();
        for object in &scene.objects {
            first_mesh.push(meshes.len() as u32);
            for mesh in &object.meshes {
                let textured = mesh.material.base_color_texture.is_some() && mesh.uvs.is_some();
                meshes.push(MeshShading {
                    base_color: mesh.material.base_color,
                    instance_id: object.instance_id,
                    flat: mesh.colors.is_none() && !textured,
                });
            }
        }
        let slots = (0..caster.triangle_count() as u32)
            .map(|slot| {
                let (object, mesh) = caster.object_mesh(slot);
                SlotSurface {
                    normal: caster.face_normal(slot).to_array(),
                    mesh: first_mesh[object as usize] + mesh,
                }
            })
            .collect();
        Self { slots, meshes }
    }
}

impl SurfaceTable {
    /// Whether BVH slot `slot`'s mesh is shaded by its base colour alone.
    #[inline]
    pub(crate) fn slot_is_flat(&self, slot: u32) -> bool {
        self.meshes[self.slots[slot as usize].mesh as usize].flat
    }
}

/// The colour of a flat surface of colour `color` with unit normal `face_normal` (either
/// orientation) seen along `dir`, lit by `ambient + headlight * cos`, and the normal turned
/// towards the camera.
#[inline(always)]
pub(crate) fn lambert(
    color: Vec4,
    face_normal: Vec3,
    dir: Vec3,
    ambient: f32,
    headlight: f32,
) -> ([u8; 3], Vec3) {
    let mut normal = face_normal;
    if normal.dot(dir) > 0.0 {
        normal = -normal;
    }
    let cos = (-normal.dot(dir.normalize_or_zero())).max(0.0);
    let light = ambient + headlight * cos;
    let rgb =
        [color.x, color.y, color.z].map(|x| ((x * light).clamp(0.0, 1.0) * 255.0 + 0.5) as u8);
    (rgb, normal)
}

/// `x as u8` for `x` in `[0.5, 255.5]` or NaN (both give `0` for NaN), written so that it
/// vectorises: Rust's saturating `as` does not, and costs more than the rest of the shading.
#[inline(always)]
fn to_u8(x: f32) -> u8 {
    let x = if x >= 0.0 { x } else { 0.0 }; // NaN -> 0
    let x = if x <= 255.0 { x } else { 255.0 }; // (255, 255.5] truncates to 255 either way
    // SAFETY: `x` is finite and in [0, 255] here, so it truncates to an `i32` in range.
    (unsafe { x.to_int_unchecked::<i32>() }) as u8
}

/// [`lambert`] for [`LANES`] pixels at once, structure-of-arrays, with the same arithmetic in
/// the same order (so bit for bit the same colours and normals), branch-free so that it
/// vectorises. `normal` holds the unit face normals on entry and the normals turned towards the
/// camera on return.
///
/// # Shapes
/// `color`, `normal`, `dir`: `[x, y, z][lane]`; the result is `[r, g, b][lane]`.
#[inline(always)]
pub(crate) fn lambert_lanes(
    color: &[[f32; LANES]; 3],
    normal: &mut [[f32; LANES]; 3],
    dir: &[[f32; LANES]; 3],
    ambient: f32,
    headlight: f32,
) -> [[u8; LANES]; 3] {
    let mut rgb = [[0u8; LANES]; 3];
    for l in 0..LANES {
        let (dx, dy, dz) = (dir[0][l], dir[1][l], dir[2][l]);
        let (mut nx, mut ny, mut nz) = (normal[0][l], normal[1][l], normal[2][l]);
        let facing = (nx * dx) + (ny * dy) + (nz * dz);
        if facing > 0.0 {
            (nx, ny, nz) = (-nx, -ny, -nz);
        }
        // `dir.normalize_or_zero()`, as glam computes it.
        let rcp = 1.0 / ((dx * dx) + (dy * dy) + (dz * dz)).sqrt();
        let keep = rcp.is_finite() && rcp > 0.0;
        let (ux, uy, uz) = if keep {
            (dx * rcp, dy * rcp, dz * rcp)
        } else {
            (0.0, 0.0, 0.0)
        };
        let cos = (-((nx * ux) + (ny * uy) + (nz * uz))).max(0.0);
        let light = ambient + headlight * cos;
        for k in 0..3 {
            rgb[k][l] = to_u8((color[k][l] * light).clamp(0.0, 1.0) * 255.0 + 0.5);
        }
        (normal[0][l], normal[1][l], normal[2][l]) = (nx, ny, nz);
    }
    rgb
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn to_u8_is_the_saturating_cast_on_its_domain() {
        // Every f32 in [0.5, 255.5] (about 1.1e9 values would take long: every 97th bit
        // pattern, plus both ends, the half-way points and NaN).
        let (lo, hi) = (0.5f32.to_bits(), 255.5f32.to_bits());
        let mut checked = 0;
        for bits in (lo..=hi).step_by(97).chain([lo, hi]) {
            let x = f32::from_bits(bits);
            assert_eq!(to_u8(x), x as u8, "{x}");
            checked += 1;
        }
        for k in 0..=255u8 {
            for x in [f32::from(k) + 0.5, f32::from(k) + 0.499_99] {
                if (0.5..=255.5).contains(&x) {
                    assert_eq!(to_u8(x), x as u8, "{x}");
                }
            }
        }
        assert_eq!(to_u8(f32::NAN), 0, "NaN as u8 is 0");
        assert!(checked > 100_000);
    }
}
