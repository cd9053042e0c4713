//! [`RayCaster`]: first-hit ray casting against every triangle of a [`Scene`] through one BVH.
//!
//! The BVH is [`obvhs`]'s compressed-wide BVH (CWBVH, 8-wide nodes traversed with SSE), built
//! with PLOC plus reinsertion. It was chosen by measurement against obvhs's binary BVH and
//! parry's BVH on the anchor scene (see `BENCHMARKS.md`, section "Renderer").

use obvhs::{
    BvhBuildParams, bvh2::Bvh2, cwbvh::CwBvh, ray::Ray as ObRay, ray::RayHit as ObHit,
    rt_triangle::RtTriangle, triangle::Triangle,
};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::math::{Vec2, Vec3};
use crate::scene::Scene;

use super::ray::{Ray, RayHit};

/// Which BVH layout a [`RayCaster`] builds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BvhLayout {
    /// obvhs compressed-wide BVH (8 children per node, quantised boxes); the fastest measured.
    #[default]
    Cwbvh,
    /// obvhs binary BVH with multi-triangle leaves.
    Bvh2,
}

/// How much effort the BVH build spends on tree quality (obvhs's presets).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BvhQuality {
    /// Fastest build, slowest traversal.
    Fast,
    /// obvhs's "medium" preset: about Embree's build time with faster traversal.
    #[default]
    Medium,
    /// Spatial splits and more reinsertion: slower build, fastest traversal.
    High,
}

impl BvhQuality {
    fn params(self) -> BvhBuildParams {
        match self {
            Self::Fast => BvhBuildParams::fast_build(),
            Self::Medium => BvhBuildParams::medium_build(),
            Self::High => BvhBuildParams::slow_build(),
        }
    }
}

/// Options of a [`RayCaster`] build.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct RayCasterConfig {
    /// BVH layout; default [`BvhLayout::Cwbvh`].
    pub layout: BvhLayout,
    /// Build effort; default [`BvhQuality::Medium`].
    pub quality: BvhQuality,
}

/// Where a triangle comes from, indexed by the BVH's primitive order.
#[derive(Clone, Copy, Debug)]
struct TriangleRef {
    triangle: u32,
    object: u32,
    mesh: u32,
    mesh_triangle: u32,
    instance_id: u32,
}

enum Tree {
    Cw(CwBvh),
    Binary(Bvh2),
}

/// First-hit ray casting against all triangles of a scene.
///
/// Built once per scene ([`RayCaster::new`]); queries are `&self` and thread-safe. Results do not
/// depend on the number of threads.
pub struct RayCaster {
    tree: Tree,
    /// Triangles in BVH primitive order.
    triangles: Vec<RtTriangle>,
    /// Provenance of `triangles[i]`.
    refs: Vec<TriangleRef>,
}

impl std::fmt::Debug for RayCaster {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RayCaster")
            .field("triangles", &self.triangles.len())
            .finish_non_exhaustive()
    }
}

fn vec3a(v: Vec3) -> parry3d::glamx::glam::Vec3A {
    parry3d::glamx::glam::Vec3A::new(v.x, v.y, v.z)
}

impl RayCaster {
    /// Builds the BVH over every triangle of `scene` with the default config.
    pub fn new(scene: &Scene) -> Self {
        Self::with_config(scene, RayCasterConfig::default())
    }

    /// Builds the BVH over every triangle of `scene`.
    pub fn with_config(scene: &Scene, config: RayCasterConfig) -> Self {
        let mut tris = Vec::with_capacity(scene.triangle_count());
        let mut refs = Vec::with_capacity(scene.triangle_count());
        for (oi, object) in scene.objects.iter().enumerate() {
            for (mi, mesh) in object.meshes.iter().enumerate() {
                for ti in 0..mesh.triangles.len() {
                    let [a, b, c] = mesh.triangle(ti);
                    tris.push(Triangle {
                        v0: vec3a(a),
                        v1: vec3a(b),
                        v2: vec3a(c),
                    });
                    refs.push(TriangleRef {
                        triangle: refs.len() as u32,
                        object: oi as u32,
                        mesh: mi as u32,
                        mesh_triangle: ti as u32,
                        instance_id: object.instance_id,
                    });
                }
            }
        }
        let mut unused = std::time::Duration::ZERO;
        let params = config.quality.params();
        let (tree, order) = if tris.is_empty() {
            (Tree::Binary(Bvh2::default()), Vec::new())
        } else {
            match config.layout {
                BvhLayout::Cwbvh => {
                    let bvh =
                        obvhs::cwbvh::builder::build_cwbvh_from_tris(&tris, params, &mut unused);
                    let order = bvh.primitive_indices.clone();
                    (Tree::Cw(bvh), order)
                }
                BvhLayout::Bvh2 => {
                    let bvh =
                        obvhs::bvh2::builder::build_bvh2_from_tris(&tris, params, &mut unused);
                    let order = bvh.primitive_indices.clone();
                    (Tree::Binary(bvh), order)
                }
            }
        };
        let triangles = order
            .iter()
            .map(|&i| RtTriangle::from(&tris[i as usize]))
            .collect();
        let refs = order.iter().map(|&i| refs[i as usize]).collect();
        Self {
            tree,
            triangles,
            refs,
        }
    }

    /// Number of triangles in the BVH.
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// Closest hit along `ray` as `(t, BVH primitive slot)`; the cheap core of every query.
    #[inline]
    fn closest(&self, ray: &Ray) -> Option<(f32, u32)> {
        let ob = ObRay::new(vec3a(ray.origin), vec3a(ray.direction), 0.0, ray.t_max);
        let mut hit = ObHit::none();
        let tris = &self.triangles;
        let found = match &self.tree {
            Tree::Cw(bvh) => bvh.ray_traverse(ob, &mut hit, |r, id| tris[id].intersect(r)),
            Tree::Binary(bvh) => {
                if bvh.nodes.is_empty() {
                    return None;
                }
                bvh.ray_traverse(ob, &mut hit, |r, id| tris[id].intersect(r))
            }
        };
        found.then_some((hit.t, hit.primitive_id))
    }

    /// The first triangle `ray` hits within `[0, ray.t_max]`, or `None`.
    pub fn cast(&self, ray: &Ray) -> Option<RayHit> {
        let (t, slot) = self.closest(ray)?;
        let tri = &self.triangles[slot as usize];
        let r = self.refs[slot as usize];
        let ob = ObRay::new(vec3a(ray.origin), vec3a(ray.direction), 0.0, ray.t_max);
        let uv = tri.compute_barycentric(&ob);
        Some(RayHit {
            t,
            triangle: r.triangle,
            object: r.object,
            mesh: r.mesh,
            mesh_triangle: r.mesh_triangle,
            instance_id: r.instance_id,
            barycentric: Vec2::new(uv.x, uv.y),
        })
    }

    /// Only the hit distance `t` and the global triangle index (the Embree benchmark's output).
    #[inline]
    pub fn cast_t(&self, ray: &Ray) -> Option<(f32, u32)> {
        self.closest(ray)
            .map(|(t, slot)| (t, self.refs[slot as usize].triangle))
    }

    /// Casts every ray of `rays` in parallel (rayon, chunks of 256), writing `out[i]` for
    /// `rays[i]`. The result does not depend on the thread count.
    ///
    /// # Shapes
    /// `out.len() == rays.len()`; extra elements of either are ignored.
    pub fn cast_many(&self, rays: &[Ray], out: &mut [Option<RayHit>]) {
        out.par_chunks_mut(256)
            .zip(rays.par_chunks(256))
            .for_each(|(o, r)| {
                for (o, r) in o.iter_mut().zip(r) {
                    *o = self.cast(r);
                }
            });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Mesh, SceneObject};

    /// A scene with `n` random triangles in the unit cube, two objects.
    fn random_scene(n: usize, seed: u64) -> Scene {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut objects = Vec::new();
        for id in 1..=2u32 {
            let mut positions = Vec::new();
            let mut triangles = Vec::new();
            for i in 0..n / 2 {
                let c = Vec3::new(rng.random(), rng.random(), rng.random());
                for _ in 0..3 {
                    let d = Vec3::new(rng.random(), rng.random(), rng.random()) - 0.5;
                    positions.push(c + 0.3 * d);
                }
                let k = 3 * i as u32;
                triangles.push([k, k + 1, k + 2]);
            }
            objects.push(SceneObject {
                name: format!("o{id}"),
                label: "thing".into(),
                description: None,
                instance_id: id * 10,
                meshes: vec![Mesh::new(positions, triangles)],
            });
        }
        Scene::from_objects(objects)
    }

    /// Brute-force Möller–Trumbore in f64: (t, global triangle).
    fn brute(scene: &Scene, ray: &Ray) -> Option<(f64, u32)> {
        let mut best: Option<(f64, u32)> = None;
        let mut g = 0u32;
        let d = ray.direction.as_dvec3();
        let o = ray.origin.as_dvec3();
        for obj in &scene.objects {
            for m in &obj.meshes {
                for i in 0..m.triangles.len() {
                    let [a, b, c] = m.triangle(i).map(|v| v.as_dvec3());
                    let e1 = b - a;
                    let e2 = c - a;
                    let p = d.cross(e2);
                    let det = e1.dot(p);
                    if det.abs() > 1e-15 {
                        let s = o - a;
                        let u = s.dot(p) / det;
                        let q = s.cross(e1);
                        let v = d.dot(q) / det;
                        let t = e2.dot(q) / det;
                        if u >= 0.0
                            && v >= 0.0
                            && u + v <= 1.0
                            && t >= 0.0
                            && best.is_none_or(|b| t < b.0)
                        {
                            best = Some((t, g));
                        }
                    }
                    g += 1;
                }
            }
        }
        best
    }

    #[test]
    fn matches_brute_force_for_both_layouts() {
        use rand::{Rng, SeedableRng};
        let scene = random_scene(2000, 1);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        for layout in [BvhLayout::Cwbvh, BvhLayout::Bvh2] {
            let caster = RayCaster::with_config(
                &scene,
                RayCasterConfig {
                    layout,
                    ..Default::default()
                },
            );
            assert_eq!(caster.triangle_count(), 2000);
            let mut hits = 0;
            for _ in 0..2000 {
                let o = Vec3::new(rng.random(), rng.random(), rng.random()) * 3.0 - 1.0;
                let target = Vec3::new(rng.random(), rng.random(), rng.random());
                let ray = Ray::new(o, target - o);
                let ours = caster.cast(&ray);
                let truth = brute(&scene, &ray);
                match (ours, truth) {
                    (None, None) => {}
                    (Some(h), Some((t, g))) => {
                        hits += 1;
                        assert!(
                            (f64::from(h.t) - t).abs() < 1e-4 * t.max(1.0),
                            "{} vs {t}",
                            h.t
                        );
                        if h.triangle != g {
                            // A tie between overlapping triangles at the same depth.
                            let (t2, _) = brute(&scene, &ray).unwrap();
                            assert!((f64::from(h.t) - t2).abs() < 1e-5);
                        }
                        // Object / instance bookkeeping matches the global index.
                        let obj = (h.triangle / 1000) as usize;
                        assert_eq!(h.object as usize, obj);
                        assert_eq!(h.instance_id, 10 * (obj as u32 + 1));
                        assert_eq!(h.mesh_triangle, h.triangle % 1000);
                        // Barycentrics reproduce the hit point.
                        let m = &scene.objects[obj].meshes[h.mesh as usize];
                        let [a, b, c] = m.triangle(h.mesh_triangle as usize);
                        let (u, v) = (h.barycentric.x, h.barycentric.y);
                        let p = (1.0 - u - v) * a + u * b + v * c;
                        assert!((p - ray.at(h.t)).length() < 1e-4, "{p} vs {}", ray.at(h.t));
                    }
                    (a, b) => panic!("mismatch {a:?} vs {b:?}"),
                }
            }
            assert!(hits > 200, "too few hits to be a test: {hits}");
        }
    }

    #[test]
    fn t_max_and_empty_scene() {
        let scene = random_scene(200, 3);
        let caster = RayCaster::new(&scene);
        let [a, b, c] = scene.objects[0].meshes[0].triangle(0);
        let o = Vec3::new(0.5, 0.5, -1.0);
        let ray = Ray::new(o, (a + b + c) / 3.0 - o);
        let full = caster.cast(&ray).expect("hits the cloud");
        assert!(caster.cast(&ray.with_t_max(full.t * 0.99)).is_none());
        let empty = RayCaster::new(&Scene::default());
        assert!(empty.cast(&ray).is_none());
        let mut out = vec![None; 1];
        empty.cast_many(&[ray], &mut out);
        assert!(out[0].is_none());
    }
}
