//! Exact ground-truth queries on a scene: distance to the nearest surface (signed where the
//! surface is closed), the object it belongs to, ray casts and bounds.
//!
//! These are the references learned maps are measured against; they are exact (parry's BVH
//! over every triangle, exact point-triangle projection).

use parry3d::query::{PointQuery, Ray, RayCast};
use parry3d::shape::{CompositeShapeRef, TriMesh, TriMeshFlags};
use rayon::prelude::*;

use crate::math::Vec3;

use super::error::SceneError;
use super::model::Scene;
use super::object::SceneObject;

/// The nearest surface to a query point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceDistance {
    /// Distance to the nearest surface, metres; negative inside a closed surface.
    pub signed_distance_m: f32,
    /// The nearest point on a surface.
    pub closest_point: Vec3,
    /// Instance id of the object owning that surface.
    pub instance_id: u32,
}

impl SurfaceDistance {
    /// The unsigned distance, metres.
    pub fn distance_m(&self) -> f32 {
        self.signed_distance_m.abs()
    }
}

/// The first surface hit by a ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayHit {
    /// Ray parameter of the hit: the distance in metres for a unit direction.
    pub t: f32,
    /// The hit point.
    pub point: Vec3,
    /// Unit geometric normal of the hit triangle, facing the ray origin.
    pub normal: Vec3,
    /// Instance id of the object hit.
    pub instance_id: u32,
}

/// A closed, consistently oriented connected surface: its interior counts as "inside".
struct ClosedPart {
    mesh: TriMesh,
    lo: Vec3,
    hi: Vec3,
}

/// Exact ground-truth geometry of a [`Scene`].
pub struct GroundTruth {
    all: TriMesh,
    triangle_object: Vec<u32>,
    closed: Vec<ClosedPart>,
    bounds: (Vec3, Vec3),
    floor_z: f32,
}

impl std::fmt::Debug for GroundTruth {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GroundTruth")
            .field("triangles", &self.triangle_object.len())
            .field("closed_parts", &self.closed.len())
            .field("bounds", &self.bounds)
            .finish()
    }
}

impl GroundTruth {
    /// The ground truth of some objects alone (one object, the objects of a label): what
    /// goal regions, success radii and label distances are measured against.
    ///
    /// # Errors
    /// [`SceneError::InvalidMesh`] when they have no triangles.
    pub fn of_objects<'a>(
        objects: impl IntoIterator<Item = &'a SceneObject>,
    ) -> Result<Self, SceneError> {
        Self::new(&Scene::from_objects(objects.into_iter().cloned().collect()))
    }

    /// Builds the BVH over all triangles of `scene` and finds its closed parts.
    ///
    /// # Errors
    /// [`SceneError::InvalidMesh`] when the scene has no triangles.
    pub fn new(scene: &Scene) -> Result<Self, SceneError> {
        let source = scene.source.clone().unwrap_or_default();
        let mut vertices = Vec::new();
        let mut indices = Vec::new();
        let mut triangle_object = Vec::new();
        let mut closed = Vec::new();
        for object in &scene.objects {
            for mesh in &object.meshes {
                let base = vertices.len() as u32;
                vertices.extend_from_slice(&mesh.positions);
                for t in &mesh.triangles {
                    indices.push([t[0] + base, t[1] + base, t[2] + base]);
                    triangle_object.push(object.instance_id);
                }
                for (verts, tris) in closed_components(&mesh.positions, &mesh.triangles) {
                    let (lo, hi) = verts.iter().fold(
                        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
                        |(l, h), p| (l.min(*p), h.max(*p)),
                    );
                    if let Ok(mesh) = TriMesh::with_flags(verts, tris, TriMeshFlags::ORIENTED) {
                        closed.push(ClosedPart { mesh, lo, hi });
                    }
                }
            }
        }
        if indices.is_empty() {
            return Err(SceneError::InvalidMesh {
                path: source,
                mesh: "<all>".into(),
                message: "the scene has no triangles".into(),
            });
        }
        let all = TriMesh::new(vertices, indices).map_err(|e| SceneError::InvalidMesh {
            path: source.clone(),
            mesh: "<all>".into(),
            message: format!("{e:?}"),
        })?;
        let bounds = scene.bounds().unwrap_or((Vec3::ZERO, Vec3::ZERO));
        let floor_z = scene.floor_z().unwrap_or(bounds.0.z);
        Ok(Self {
            all,
            triangle_object,
            closed,
            bounds,
            floor_z,
        })
    }

    /// Axis-aligned bounds `(min, max)` of the scene, metres.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        self.bounds
    }

    /// The floor height, metres (see [`Scene::floor_z`]).
    pub fn floor_z(&self) -> f32 {
        self.floor_z
    }

    /// Number of closed parts (whose inside gives negative distances).
    pub fn closed_part_count(&self) -> usize {
        self.closed.len()
    }

    /// Whether `point` lies inside a closed part of the scene.
    pub fn is_inside(&self, point: Vec3) -> bool {
        self.closed.iter().any(|c| {
            point.cmpge(c.lo).all()
                && point.cmple(c.hi).all()
                && c.mesh.project_local_point(point, false).is_inside
        })
    }

    /// The exact distance from `point` to the nearest surface, signed (negative inside closed
    /// parts), with the owning object.
    pub fn distance(&self, point: Vec3) -> SurfaceDistance {
        let (tri, proj) = CompositeShapeRef(&self.all)
            .project_local_point(point, f32::MAX, false)
            .unwrap_or((0, parry3d::query::PointProjection::new(false, point)));
        let unsigned = (proj.point - point).length();
        let sign = if self.is_inside(point) { -1.0 } else { 1.0 };
        SurfaceDistance {
            signed_distance_m: sign * unsigned,
            closest_point: proj.point,
            instance_id: self.triangle_object.get(tri as usize).copied().unwrap_or(0),
        }
    }

    /// [`Self::distance`] for many points, in parallel; same order as `points`.
    pub fn distances(&self, points: &[Vec3]) -> Vec<SurfaceDistance> {
        points.par_iter().map(|p| self.distance(*p)).collect()
    }

    /// The first surface hit by the ray `origin + t * direction`, `0 <= t <= max_t`.
    /// `direction` need not be unit length (`t` is then in units of its length).
    pub fn cast_ray(&self, origin: Vec3, direction: Vec3, max_t: f32) -> Option<RayHit> {
        let ray = Ray::new(origin, direction);
        let (tri, hit) =
            CompositeShapeRef(&self.all).cast_local_ray_and_get_normal(&ray, max_t, false)?;
        let mut normal = hit.normal.normalize_or_zero();
        if normal.dot(direction) > 0.0 {
            normal = -normal;
        }
        Some(RayHit {
            t: hit.time_of_impact,
            point: ray.point_at(hit.time_of_impact),
            normal,
            instance_id: self.triangle_object.get(tri as usize).copied().unwrap_or(0),
        })
    }

    /// The merged parry mesh of every triangle (for advanced queries).
    pub fn trimesh(&self) -> &TriMesh {
        &self.all
    }

    /// Instance id of each triangle of [`Self::trimesh`].
    pub fn triangle_objects(&self) -> &[u32] {
        &self.triangle_object
    }

    /// Whether the segment from `a` to `b` hits any surface.
    pub fn segment_hits(&self, a: Vec3, b: Vec3) -> bool {
        let d = b - a;
        self.all.intersects_local_ray(&Ray::new(a, d), 1.0)
    }
}

/// The closed connected components of a mesh, each as its own vertex and index lists.
///
/// Vertices are welded by exact position; a component is closed when each of its directed
/// edges has exactly one opposite twin.
fn closed_components(
    positions: &[Vec3],
    triangles: &[[u32; 3]],
) -> Vec<(Vec<Vec3>, Vec<[u32; 3]>)> {
    use std::collections::HashMap;
    let mut weld: HashMap<[u32; 3], u32> = HashMap::new();
    let mut welded_pos = Vec::new();
    let ids: Vec<u32> = positions
        .iter()
        .map(|p| {
            let key = [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()];
            *weld.entry(key).or_insert_with(|| {
                welded_pos.push(*p);
                welded_pos.len() as u32 - 1
            })
        })
        .collect();
    let tris: Vec<[u32; 3]> = triangles
        .iter()
        .map(|t| [ids[t[0] as usize], ids[t[1] as usize], ids[t[2] as usize]])
        .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
        .collect();
    // union-find over welded vertices
    let mut parent: Vec<u32> = (0..welded_pos.len() as u32).collect();
    fn find(parent: &mut [u32], mut x: u32) -> u32 {
        while parent[x as usize] != x {
            parent[x as usize] = parent[parent[x as usize] as usize];
            x = parent[x as usize];
        }
        x
    }
    for t in &tris {
        let a = find(&mut parent, t[0]);
        for &v in &t[1..] {
            let b = find(&mut parent, v);
            parent[b as usize] = a;
        }
    }
    let mut by_root: HashMap<u32, Vec<[u32; 3]>> = HashMap::new();
    for t in &tris {
        let r = find(&mut parent, t[0]);
        by_root.entry(r).or_default().push(*t);
    }
    let mut roots: Vec<u32> = by_root.keys().copied().collect();
    roots.sort_unstable();
    let mut out = Vec::new();
    for r in roots {
        let comp = &by_root[&r];
        let mut edges: HashMap<(u32, u32), u32> = HashMap::new();
        for t in comp {
            for k in 0..3 {
                *edges.entry((t[k], t[(k + 1) % 3])).or_insert(0) += 1;
            }
        }
        let closed = edges
            .iter()
            .all(|(&(a, b), &n)| n == 1 && edges.get(&(b, a)) == Some(&1));
        if !closed {
            continue;
        }
        let mut remap: HashMap<u32, u32> = HashMap::new();
        let mut verts = Vec::new();
        let local: Vec<[u32; 3]> = comp
            .iter()
            .map(|t| {
                t.map(|v| {
                    *remap.entry(v).or_insert_with(|| {
                        verts.push(welded_pos[v as usize]);
                        verts.len() as u32 - 1
                    })
                })
            })
            .collect();
        out.push((verts, local));
    }
    out
}
