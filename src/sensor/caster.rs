//! [`RayCaster`]: first-hit ray casting against every triangle of a [`Scene`] through one BVH.
//!
//! The BVH is built by [`obvhs`] (PLOC plus reinsertion). Camera rays traverse a flattened copy
//! of its binary tree as 32-ray packets (8 x 4 pixel tiles, SIMD code compiled for AVX2 and
//! AVX-512 and picked at run time, see
//! `packet.rs`); single rays use obvhs's own traversal. This was chosen by measurement against
//! obvhs's compressed-wide BVH (CWBVH) with single-ray traversal and parry's BVH on the
//! Embree anchor's scene (see `BENCHMARKS.md`, section "Renderer").

use obvhs::{
    BvhBuildParams, bvh2::Bvh2, cwbvh::CwBvh, ray::Ray as ObRay, ray::RayHit as ObHit,
    rt_triangle::RtTriangle, triangle::Triangle,
};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::math::{Vec2, Vec3};
use crate::scene::Scene;

use super::packet::{LANES, Packet, PacketBvh};
use super::ray::{Ray, RayHit};

/// Which BVH layout a [`RayCaster`] builds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BvhLayout {
    /// obvhs compressed-wide BVH (8 children per node, quantised boxes), single-ray traversal:
    /// the fastest for scattered rays.
    Cwbvh,
    /// obvhs binary BVH with multi-triangle leaves; coherent rays (camera tiles) traverse it as
    /// 32-ray packets (the fastest measured for camera rays, so the default).
    #[default]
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
    /// BVH layout; default [`BvhLayout::Bvh2`].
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

/// Closest hits of one packet of rays (`slot == u32::MAX`: no hit).
pub(crate) struct TileHits {
    /// Hit parameters.
    pub(crate) t: [f32; LANES],
    /// BVH slots hit.
    pub(crate) slot: [u32; LANES],
    /// Barycentric `(u, v)` per lane.
    pub(crate) bary: [[f32; LANES]; 2],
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
    /// Packet-traversal copy of a binary tree, when there is one.
    packet: Option<PacketBvh>,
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
        let triangles: Vec<RtTriangle> = order
            .iter()
            .map(|&i| RtTriangle::from(&tris[i as usize]))
            .collect();
        let refs = order.iter().map(|&i| refs[i as usize]).collect();
        let packet = match &tree {
            Tree::Binary(bvh) => PacketBvh::from_bvh2(bvh, &triangles),
            Tree::Cw(_) => None,
        };
        Self {
            tree,
            triangles,
            refs,
            packet,
        }
    }

    /// Number of triangles in the BVH.
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// Closest hit along `ray` as `(t, BVH primitive slot)`; the cheap core of every query.
    #[inline]
    fn closest(&self, ray: &Ray) -> Option<(f32, u32)> {
        let ob = ObRay::new(
            vec3a(ray.origin),
            vec3a(ray.direction),
            f32::MIN_POSITIVE,
            ray.t_max,
        );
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

    /// The first triangle `ray` hits with `t` in `(0, ray.t_max]`, or `None`.
    pub fn cast(&self, ray: &Ray) -> Option<RayHit> {
        let (t, slot) = self.closest(ray)?;
        Some(self.hit_record(t, slot, self.barycentric(ray, slot)))
    }

    /// Closest hits of [`LANES`] unbounded rays from one origin, as a packet when the tree
    /// allows it.
    #[inline]
    pub(crate) fn cast_tile(&self, origin: Vec3, dirs: &[Vec3; LANES]) -> TileHits {
        let mut d = [[0.0; LANES]; 3];
        for (l, v) in dirs.iter().enumerate() {
            d[0][l] = v.x;
            d[1][l] = v.y;
            d[2][l] = v.z;
        }
        self.cast_tile_lanes(origin, &d)
    }

    /// [`RayCaster::cast_tile`] with the directions as lanes, `[x, y, z][lane]` (the packet's
    /// own layout).
    #[inline(always)]
    pub(crate) fn cast_tile_lanes(&self, origin: Vec3, dirs: &[[f32; LANES]; 3]) -> TileHits {
        match &self.packet {
            Some(bvh) => {
                let mut p = Packet::new(origin.to_array(), *dirs);
                bvh.traverse(&mut p);
                TileHits {
                    t: p.t,
                    slot: p.slot,
                    bary: p.bary,
                }
            }
            None => {
                let mut hits = TileHits {
                    t: [f32::INFINITY; LANES],
                    slot: [u32::MAX; LANES],
                    bary: [[0.0; LANES]; 2],
                };
                let [xs, ys, zs] = dirs;
                for (l, ((&x, &y), &z)) in xs.iter().zip(ys).zip(zs).enumerate() {
                    let ray = Ray::new(origin, Vec3::new(x, y, z));
                    if let Some((t, slot)) = self.closest(&ray) {
                        let uv = self.barycentric(&ray, slot);
                        hits.t[l] = t;
                        hits.slot[l] = slot;
                        hits.bary[0][l] = uv.x;
                        hits.bary[1][l] = uv.y;
                    }
                }
                hits
            }
        }
    }

    /// Unit geometric normal of the triangle in BVH slot `slot`, oriented like the mesh's
    /// counter-clockwise winding (`(b - a) x (c - a)`).
    #[inline]
    pub(crate) fn face_normal(&self, slot: u32) -> Vec3 {
        let n = self.triangles[slot as usize].compute_normal();
        Vec3::new(n.x, n.y, n.z)
    }

    /// The object (index in `scene.objects`) and mesh (index in its `meshes`) of BVH slot
    /// `slot`.
    #[inline]
    pub(crate) fn object_mesh(&self, slot: u32) -> (u32, u32) {
        let r = self.refs[slot as usize];
        (r.object, r.mesh)
    }

    /// The global triangle index of BVH slot `slot`.
    #[inline]
    pub(crate) fn global_triangle(&self, slot: u32) -> u32 {
        self.refs[slot as usize].triangle
    }

    /// Barycentrics of `ray`'s hit on the triangle in BVH slot `slot`.
    fn barycentric(&self, ray: &Ray, slot: u32) -> Vec2 {
        let ob = ObRay::new(vec3a(ray.origin), vec3a(ray.direction), 0.0, ray.t_max);
        let uv = self.triangles[slot as usize].compute_barycentric(&ob);
        Vec2::new(uv.x, uv.y)
    }

    /// The full hit record of a hit at `t` on BVH slot `slot` with barycentrics `barycentric`.
    #[inline]
    pub(crate) fn hit_record(&self, t: f32, slot: u32, barycentric: Vec2) -> RayHit {
        let r = self.refs[slot as usize];
        RayHit {
            t,
            triangle: r.triangle,
            object: r.object,
            mesh: r.mesh,
            mesh_triangle: r.mesh_triangle,
            instance_id: r.instance_id,
            barycentric,
        }
    }

    /// Casts unbounded rays that share `origin` (such as one camera's pixel rays, best in 8 x 4
    /// pixel tiles, consecutive directions per tile), [`LANES`] at a time as packets, in parallel.
    /// Same results as [`RayCaster::cast`] per ray (up to ties between coincident triangles).
    ///
    /// # Shapes
    /// `out.len() == directions.len()`; extra elements of either are ignored.
    pub fn cast_from_origin(&self, origin: Vec3, directions: &[Vec3], out: &mut [Option<RayHit>]) {
        out.par_chunks_mut(LANES)
            .zip(directions.par_chunks(LANES))
            .for_each(|(o, d)| {
                let mut dirs = [d[0]; LANES];
                dirs[..d.len()].copy_from_slice(d);
                let h = self.cast_tile(origin, &dirs);
                for (l, o) in o.iter_mut().enumerate().take(d.len()) {
                    *o = (h.slot[l] != u32::MAX).then(|| {
                        self.hit_record(h.t[l], h.slot[l], Vec2::new(h.bary[0][l], h.bary[1][l]))
                    });
                }
            });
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
                ..Default::default()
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

    /// Runs `check` on a caster of `scene` for each BVH layout (the default config
    /// otherwise), with one `rng` seeded `seed` for all of them.
    fn for_each_layout(
        scene: &Scene,
        seed: u64,
        mut check: impl FnMut(&RayCaster, &mut rand_chacha::ChaCha8Rng),
    ) {
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        for layout in [BvhLayout::Cwbvh, BvhLayout::Bvh2] {
            let config = RayCasterConfig {
                layout,
                ..Default::default()
            };
            check(&RayCaster::with_config(scene, config), &mut rng);
        }
    }

    #[test]
    fn matches_brute_force_for_both_layouts() {
        use rand::Rng;
        let scene = random_scene(2000, 1);
        for_each_layout(&scene, 2, |caster, rng| {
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
        });
    }

    #[test]
    fn packets_match_single_rays() {
        use rand::Rng;
        let scene = random_scene(3000, 4);
        for_each_layout(&scene, 5, |caster, rng| {
            let origin = Vec3::new(-0.5, 0.4, 0.6);
            // Coherent bundles and scattered directions, 1003 rays (a partial last packet).
            let dirs: Vec<Vec3> = (0..1003)
                .map(|i| {
                    let base = Vec3::new(1.0, 0.1 * (i / 16) as f32 / 60.0, 0.0);
                    if i % 5 == 0 {
                        Vec3::new(rng.random(), rng.random(), rng.random()) - 0.3
                    } else {
                        base + 0.01 * Vec3::new(0.0, (i % 4) as f32, (i % 16 / 4) as f32)
                    }
                })
                .collect();
            let mut out = vec![None; dirs.len()];
            caster.cast_from_origin(origin, &dirs, &mut out);
            let mut hits = 0;
            for (d, o) in dirs.iter().zip(&out) {
                let single = caster.cast(&Ray::new(origin, *d));
                assert_eq!(single.is_some(), o.is_some());
                if let (Some(a), Some(b)) = (single, o) {
                    hits += 1;
                    assert!((a.t - b.t).abs() <= 1e-6 * a.t, "{} vs {}", a.t, b.t);
                    assert!(a.triangle == b.triangle || (a.t - b.t).abs() == 0.0);
                    assert!(
                        (a.barycentric - b.barycentric).length() < 1e-3 || a.triangle != b.triangle
                    );
                }
            }
            assert!(hits > 300, "{hits}");
        });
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
