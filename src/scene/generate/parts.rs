//! [`Parts`]: closed primitives gathered into as few meshes per colour as keep every mesh
//! closed.
//!
//! Each primitive is a closed surface. Appending one to a mesh keeps the mesh closed when the
//! two share no vertex position (their edges are then disjoint); a primitive that touches a
//! mesh exactly (two boxes sharing an edge) starts another mesh of the same colour instead.
//! So every mesh of a generated object is closed and ground-truth distances can be signed.

use std::collections::HashSet;

use crate::math::Vec3;
use crate::scene::Mesh;

use super::palette::Color;
use super::primitives::{append, cuboid, cylinder_z};

/// Grid steps per metre of the vertex snap (0.1 mm).
const SNAP_PER_M: f32 = 10_000.0;

fn key(p: Vec3) -> [u32; 3] {
    // +0.0 and -0.0 are the same point.
    [p.x + 0.0, p.y + 0.0, p.z + 0.0].map(f32::to_bits)
}

/// Collects closed primitives into closed meshes, one or more per colour, in first-use order.
#[derive(Default)]
pub(crate) struct Parts {
    meshes: Vec<(Color, Mesh, HashSet<[u32; 3]>)>,
}

impl Parts {
    /// Adds a closed primitive of `color`; its vertices are snapped to a 0.1 mm grid first, so
    /// that near-coincident points of different parts are either equal or clearly apart (and
    /// stay so after a rigid transform).
    pub(crate) fn add(&mut self, mut mesh: Mesh, color: Color) {
        for p in &mut mesh.positions {
            *p = (*p * SNAP_PER_M).round() / SNAP_PER_M;
        }
        let keys: Vec<[u32; 3]> = mesh.positions.iter().map(|p| key(*p)).collect();
        let target = self
            .meshes
            .iter_mut()
            .find(|(c, _, used)| *c == color && !keys.iter().any(|k| used.contains(k)));
        match target {
            Some((_, m, used)) => {
                append(m, &mesh);
                used.extend(keys);
            }
            None => {
                let material = color.material();
                self.meshes.push((
                    color,
                    mesh.with_material(material),
                    keys.into_iter().collect(),
                ));
            }
        }
    }

    /// A box from `(x0, y0, z0)` to `(x1, y1, z1)`.
    pub(crate) fn cube(&mut self, lo: [f32; 3], hi: [f32; 3], color: Color) {
        self.add(cuboid(Vec3::from_array(lo), Vec3::from_array(hi)), color);
    }

    /// Four cylindrical legs inset `inset` from the corners of a `w` x `d` footprint.
    pub(crate) fn legs(
        &mut self,
        w: f32,
        d: f32,
        inset: f32,
        radius: f32,
        height: f32,
        color: Color,
    ) {
        for (sx, sy) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            let base = Vec3::new(sx * (w / 2.0 - inset), sy * (d / 2.0 - inset), 0.0);
            self.add(cylinder_z(base, radius, height, 8), color);
        }
    }

    /// The meshes.
    pub(crate) fn finish(self) -> Vec<Mesh> {
        self.meshes.into_iter().map(|(_, m, _)| m).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::generate::palette::fixed;

    #[test]
    fn touching_boxes_go_to_separate_closed_meshes() {
        let mut p = Parts::default();
        p.cube([0.0, 0.0, 0.0], [1.0, 1.0, 1.0], fixed::METAL);
        // Shares a face with the first box: must not be merged into it.
        p.cube([1.0, 0.0, 0.0], [2.0, 1.0, 1.0], fixed::METAL);
        // Apart from both: merged into the first.
        p.cube([5.0, 0.0, 0.0], [6.0, 1.0, 1.0], fixed::METAL);
        p.cube([0.0, 0.0, 0.0], [1.0, 1.0, 1.0], fixed::DARK);
        let meshes = p.finish();
        assert_eq!(meshes.len(), 3);
        assert_eq!(meshes[0].triangles.len(), 24);
        assert!(meshes.iter().all(Mesh::is_closed));
    }
}
