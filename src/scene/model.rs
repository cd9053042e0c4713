//! The [`Scene`]: a set of labelled objects in one Z-up world frame.

use std::path::PathBuf;

use crate::math::Vec3;

use super::object::SceneObject;

/// An indoor scene: labelled objects with triangles in world coordinates (Z-up, right-handed,
/// metres).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Scene {
    /// The objects, in load order; `objects[i].instance_id` is unique.
    pub objects: Vec<SceneObject>,
    /// Where the scene was loaded from, if anywhere.
    pub source: Option<PathBuf>,
}

impl Scene {
    /// A scene from objects; instance ids are kept as given.
    pub fn from_objects(objects: Vec<SceneObject>) -> Self {
        Self {
            objects,
            source: None,
        }
    }

    /// Total number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.objects.iter().map(SceneObject::triangle_count).sum()
    }

    /// Axis-aligned bounds `(min, max)` of all geometry, or `None` for an empty scene.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        self.objects
            .iter()
            .filter_map(SceneObject::bounds)
            .reduce(|(a0, a1), (b0, b1)| (a0.min(b0), a1.max(b1)))
    }

    /// The object with this instance id.
    pub fn object_by_id(&self, instance_id: u32) -> Option<&SceneObject> {
        self.objects.iter().find(|o| o.instance_id == instance_id)
    }

    /// The distinct labels, sorted.
    pub fn labels(&self) -> Vec<String> {
        let mut labels: Vec<String> = self.objects.iter().map(|o| o.label.clone()).collect();
        labels.sort();
        labels.dedup();
        labels
    }

    /// The floor height (metres): the lowest height at which a large share of upward-facing
    /// surface lies.
    ///
    /// Upward-facing triangle area is binned in 2 cm bins; the floor is the lowest bin holding
    /// at least 20 % of the largest bin's area (so a thin rug or a low step does not win over
    /// the floor, while a table top above the floor never does). `None` when the scene has no
    /// upward-facing surface.
    pub fn floor_z(&self) -> Option<f32> {
        const BIN_M: f32 = 0.02;
        let (lo, hi) = self.bounds()?;
        let bins = (((hi.z - lo.z) / BIN_M).ceil() as usize).max(1) + 1;
        let mut area = vec![0.0f64; bins];
        let mut height_sum = vec![0.0f64; bins];
        for mesh in self.objects.iter().flat_map(|o| &o.meshes) {
            for i in 0..mesh.triangles.len() {
                let [a, b, c] = mesh.triangle(i);
                let n = (b - a).cross(c - a);
                let len = n.length();
                if len <= 0.0 || n.z / len < 0.9 {
                    continue;
                }
                let z = (a.z + b.z + c.z) / 3.0;
                let bin = (((z - lo.z) / BIN_M) as usize).min(bins - 1);
                area[bin] += f64::from(0.5 * len);
                height_sum[bin] += f64::from(0.5 * len * z);
            }
        }
        let max = area.iter().cloned().fold(0.0, f64::max);
        if max <= 0.0 {
            return None;
        }
        let bin = area.iter().position(|&a| a >= 0.2 * max)?;
        Some((height_sum[bin] / area[bin]) as f32)
    }
}
