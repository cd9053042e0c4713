//! [`SurfaceTable`]: what the renderer needs to shade a hit, per BVH slot, gathered once per
//! scene so that a pixel costs one table lookup instead of a walk through the scene's objects,
//! meshes and materials, and a normalisation of the triangle's normal.

use crate::math::{Vec3, Vec4};
use crate::scene::Scene;

use super::caster::RayCaster;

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
