//! One labelled object of a scene.

use crate::math::{Mat4, Vec3};

use super::mesh::Mesh;

/// A semantic object: a named, labelled set of meshes in world coordinates.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct SceneObject {
    /// The object's name as given by its source (node name, template handle).
    pub name: String,
    /// Short semantic class name, such as `"refrigerator"`.
    pub label: String,
    /// Optional free-text description, such as `"a tall white refrigerator with two doors"`.
    pub description: Option<String>,
    /// Instance id, unique within the scene; `0` is reserved for "no object" in sensor images,
    /// so loaders number objects from 1.
    pub instance_id: u32,
    /// The object's geometry, world frame (Z-up, metres).
    pub meshes: Vec<Mesh>,
    /// The transform that placed the object's asset in the world (the instance pose for
    /// Habitat objects, the Y-up to Z-up conversion for plain glTF files). Informative only:
    /// `meshes` are already in world coordinates.
    pub world_from_object: Mat4,
}

impl SceneObject {
    /// Total number of triangles over all meshes.
    pub fn triangle_count(&self) -> usize {
        self.meshes.iter().map(|m| m.triangles.len()).sum()
    }

    /// Axis-aligned bounds `(min, max)` over all meshes, or `None` when the object is empty.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        self.meshes
            .iter()
            .filter_map(Mesh::bounds)
            .reduce(|(a0, a1), (b0, b1)| (a0.min(b0), a1.max(b1)))
    }
}
