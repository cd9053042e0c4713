//! [`Renderer`]: RGB-D + instance-id images of a scene through a [`Camera`].

use std::sync::Arc;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::math::{Vec2, Vec3, Vec4};
use crate::scene::Scene;

use super::camera::Camera;
use super::caster::{RayCaster, RayCasterConfig, TileHits};
use super::frame::Frame;
#[cfg(target_arch = "x86_64")]
use super::packet::has_avx2_fma;
use super::packet::{LANES, TILE_H, TILE_W};
use super::ray::RayHit;
use super::surface::{SurfaceTable, lambert, lambert_lanes};

/// Shading and output options of a [`Renderer`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct RenderConfig {
    /// Ambient light term (default 0.3): a surface seen edge-on gets `ambient * colour`.
    pub ambient: f32,
    /// Headlight (a light at the camera) Lambert term (default 0.7): a surface seen head-on gets
    /// `(ambient + headlight) * colour`.
    pub headlight: f32,
    /// Colour of pixels without a hit (default black).
    pub background_rgb: [u8; 3],
    /// Whether to output world-frame normals (default `false`).
    pub with_normals: bool,
    /// The BVH options (default: binary BVH with packet traversal, medium quality).
    pub caster: RayCasterConfig,
}

impl Default for RenderConfig {
    fn default() -> Self {
        Self {
            ambient: 0.3,
            headlight: 0.7,
            background_rgb: [0, 0, 0],
            with_normals: false,
            caster: RayCasterConfig::default(),
        }
    }
}

/// Renders frames of one scene; owns the scene's [`RayCaster`].
///
/// Rendering is parallel over bands of image rows (rayon) and deterministic: every pixel is
/// computed independently, so the output does not depend on the thread count. Per-pixel
/// shading reads a table gathered once per scene (unit normal, mesh colour, instance id per BVH
/// slot); only meshes with vertex colours or textures interpolate per pixel.
#[derive(Debug)]
pub struct Renderer {
    scene: Arc<Scene>,
    caster: RayCaster,
    surfaces: SurfaceTable,
    config: RenderConfig,
}

impl Renderer {
    /// Builds the BVH of `scene` (the expensive step) with the default [`RenderConfig`].
    pub fn new(scene: Arc<Scene>) -> Self {
        Self::with_config(scene, RenderConfig::default())
    }

    /// Builds the BVH of `scene` with `config`.
    pub fn with_config(scene: Arc<Scene>, config: RenderConfig) -> Self {
        let caster = RayCaster::with_config(&scene, config.caster);
        let surfaces = SurfaceTable::new(&scene, &caster);
        Self {
            scene,
            caster,
            surfaces,
            config,
        }
    }

    /// The scene rendered.
    pub fn scene(&self) -> &Arc<Scene> {
        &self.scene
    }

    /// The ray caster (for custom queries).
    pub fn caster(&self) -> &RayCaster {
        &self.caster
    }

    /// The options.
    pub fn config(&self) -> &RenderConfig {
        &self.config
    }

    /// Renders all channels of one frame, its tile rows in parallel (rayon).
    pub fn render(&self, camera: &Camera) -> Frame {
        self.render_with(camera, true)
    }

    /// Renders all channels of one frame on the calling thread only: for callers that already
    /// render several frames in parallel (a [`crate::env::VecEnv`] hands whole frames to its
    /// threads). The same frame as [`Renderer::render`], bit for bit.
    pub fn render_serial(&self, camera: &Camera) -> Frame {
        self.render_with(camera, false)
    }

    fn render_with(&self, camera: &Camera, parallel: bool) -> Frame {
        let w = camera.intrinsics.width as usize;
        let n = camera.intrinsics.pixel_count();
        let mut frame = Frame {
            width: camera.intrinsics.width,
            height: camera.intrinsics.height,
            depth_m: vec![0.0; n],
            rgb: vec![self.config.background_rgb; n],
            instance_id: vec![0; n],
            normals: self.config.with_normals.then(|| vec![Vec3::ZERO; n]),
        };
        if n == 0 {
            return frame;
        }
        let rows = TILE_H * w;
        let mut normals = frame.normals.as_deref_mut().map(|v| v.chunks_mut(rows));
        let bands: Vec<Band<'_>> = frame
            .depth_m
            .chunks_mut(rows)
            .zip(frame.rgb.chunks_mut(rows))
            .zip(frame.instance_id.chunks_mut(rows))
            .map(|((depth_m, rgb), instance_id)| Band {
                depth_m,
                rgb,
                instance_id,
                normals: normals.as_mut().and_then(Iterator::next),
            })
            .collect();
        let rays = PixelRays::new(camera);
        let shade_band = |(k, band): (usize, Band<'_>)| self.render_band(&rays, k * TILE_H, band);
        if parallel {
            bands.into_par_iter().enumerate().for_each(shade_band);
        } else {
            bands.into_iter().enumerate().for_each(shade_band);
        }
        frame
    }

    /// Casts and shades the [`TILE_H`] image rows from row `v0` into `band` (pixels without a
    /// hit get the frame's background values).
    fn render_band(&self, rays: &PixelRays, v0: usize, band: Band<'_>) {
        #[cfg(target_arch = "x86_64")]
        if has_avx2_fma() {
            // SAFETY: the CPU has AVX2 and FMA (checked just above).
            return unsafe { self.render_band_avx2(rays, v0, band) };
        }
        self.render_band_with(rays, v0, band);
    }

    /// [`Renderer::render_band`] compiled for AVX2 (the same results: no operation is fused or
    /// reordered, only the vector width differs).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn render_band_avx2(&self, rays: &PixelRays, v0: usize, band: Band<'_>) {
        self.render_band_with(rays, v0, band);
    }

    #[inline(always)]
    fn render_band_with(&self, rays: &PixelRays, v0: usize, band: Band<'_>) {
        let w = rays.left.len();
        let rows_here = band.depth_m.len() / w;
        let (ambient, headlight) = (self.config.ambient, self.config.headlight);
        let Band {
            depth_m,
            rgb,
            instance_id,
            mut normals,
        } = band;
        for u0 in (0..w).step_by(TILE_W) {
            let dir = rays.tile(u0, v0, rows_here);
            let hits = self.caster.cast_tile_lanes(rays.origin, &dir);
            // Gather the hit surfaces (misses keep zeros; their pixels get the background
            // below), then shade every lane as a flat surface at once.
            let mut normal = [[0.0f32; LANES]; 3];
            let mut color = [[0.0f32; LANES]; 3];
            let mut ids = [0u32; LANES];
            let mut all_flat = true;
            for l in 0..LANES {
                let slot = hits.slot[l];
                if slot == u32::MAX {
                    continue;
                }
                let surface = self.surfaces.slots[slot as usize];
                let mesh = self.surfaces.meshes[surface.mesh as usize];
                for k in 0..3 {
                    normal[k][l] = surface.normal[k];
                    color[k][l] = mesh.base_color[k];
                }
                ids[l] = mesh.instance_id;
                all_flat &= mesh.flat;
            }
            let face_normal = normal;
            let lit = lambert_lanes(&color, &mut normal, &dir, ambient, headlight);
            // Every pixel of the tile inside the image is written, misses with the frame's
            // background values (what an unwritten pixel holds): straight runs of one tile row.
            let cols = TILE_W.min(w - u0);
            let background = self.config.background_rgb;
            for dv in 0..rows_here {
                let row = dv * w + u0;
                let lanes = dv * TILE_W..dv * TILE_W + cols;
                let hit = |l: usize| hits.slot[l] != u32::MAX;
                for (out, l) in depth_m[row..row + cols].iter_mut().zip(lanes.clone()) {
                    *out = if hit(l) { hits.t[l] } else { 0.0 };
                }
                for (out, l) in instance_id[row..row + cols].iter_mut().zip(lanes.clone()) {
                    *out = if hit(l) { ids[l] } else { 0 };
                }
                for (out, l) in rgb[row..row + cols].iter_mut().zip(lanes.clone()) {
                    *out = if hit(l) {
                        [lit[0][l], lit[1][l], lit[2][l]]
                    } else {
                        background
                    };
                }
                if let Some(out) = normals.as_deref_mut() {
                    for (out, l) in out[row..row + cols].iter_mut().zip(lanes) {
                        *out = if hit(l) {
                            Vec3::new(normal[0][l], normal[1][l], normal[2][l])
                        } else {
                            Vec3::ZERO
                        };
                    }
                }
            }
            if all_flat {
                continue;
            }
            // Vertex colours or a texture: those pixels again, interpolated.
            for dv in 0..rows_here {
                for du in 0..cols {
                    let l = dv * TILE_W + du;
                    let slot = hits.slot[l];
                    if slot == u32::MAX || self.surfaces.slot_is_flat(slot) {
                        continue;
                    }
                    let i = dv * w + u0 + du;
                    let bary = Vec2::new(hits.bary[0][l], hits.bary[1][l]);
                    let hit = self.caster.hit_record(hits.t[l], slot, bary);
                    let face = Vec3::new(face_normal[0][l], face_normal[1][l], face_normal[2][l]);
                    let d = Vec3::new(dir[0][l], dir[1][l], dir[2][l]);
                    let (c, n) = self.shade(&hit, face, d);
                    rgb[i] = c;
                    if let Some(out) = normals.as_deref_mut() {
                        out[i] = n;
                    }
                }
            }
        }
    }

    /// First-hit depth (metres along the optical axis, 0 = no hit) and global triangle index
    /// (`u32::MAX` = no hit) of every pixel: the workload the Embree anchor benchmark times.
    ///
    /// # Shapes
    /// `out` has `width * height` elements, row-major: `(depth_m, triangle)`.
    pub fn render_depth_into(&self, camera: &Camera, out: &mut [(f32, u32)]) {
        self.for_each_tile_row(camera, out, |o, hits, l| {
            *o = if hits.slot[l] == u32::MAX {
                (0.0, u32::MAX)
            } else {
                (hits.t[l], self.caster.global_triangle(hits.slot[l]))
            };
        });
    }

    /// Casts every pixel ray of `camera` in tiles (parallel over rows of tiles) and calls
    /// `f(out[pixel], hits, lane)` for each pixel (`hits.slot[lane] == u32::MAX`: no hit).
    fn for_each_tile_row<T: Send, F>(&self, camera: &Camera, out: &mut [T], f: F)
    where
        F: Fn(&mut T, &TileHits, usize) + Sync,
    {
        let w = camera.intrinsics.width as usize;
        let h = camera.intrinsics.height as usize;
        let rays = PixelRays::new(camera);
        out[..w * h]
            .par_chunks_mut(TILE_H * w)
            .enumerate()
            .for_each(|(tile_row, rows)| {
                #[cfg(target_arch = "x86_64")]
                if has_avx2_fma() {
                    // SAFETY: the CPU has AVX2 and FMA (checked just above).
                    return unsafe { self.tile_row_avx2(&rays, tile_row * TILE_H, rows, &f) };
                }
                self.tile_row(&rays, tile_row * TILE_H, rows, &f);
            });
    }

    /// One band of [`Renderer::for_each_tile_row`]: the tiles of rows `v0..` into `rows`.
    #[inline(always)]
    fn tile_row<T, F>(&self, rays: &PixelRays, v0: usize, rows: &mut [T], f: &F)
    where
        F: Fn(&mut T, &TileHits, usize),
    {
        let w = rays.left.len();
        let rows_here = rows.len() / w;
        for u0 in (0..w).step_by(TILE_W) {
            let dir = rays.tile(u0, v0, rows_here);
            let hits = self.caster.cast_tile_lanes(rays.origin, &dir);
            for l in 0..LANES {
                let (du, dv) = (l % TILE_W, l / TILE_W);
                if u0 + du < w && dv < rows_here {
                    f(&mut rows[dv * w + u0 + du], &hits, l);
                }
            }
        }
    }

    /// [`Renderer::tile_row`] compiled for AVX2 (the same results).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn tile_row_avx2<T, F>(&self, rays: &PixelRays, v0: usize, rows: &mut [T], f: &F)
    where
        F: Fn(&mut T, &TileHits, usize),
    {
        self.tile_row(rays, v0, rows, f);
    }

    /// Colour and camera-facing unit normal of a hit seen along `dir`.
    /// `face_normal` is the hit triangle's unit normal (either orientation).
    fn shade(&self, hit: &RayHit, face_normal: Vec3, dir: Vec3) -> ([u8; 3], Vec3) {
        let mesh = &self.scene.objects[hit.object as usize].meshes[hit.mesh as usize];
        let mut color: Vec4 = mesh.material.base_color;
        let textured = mesh.material.base_color_texture.is_some() && mesh.uvs.is_some();
        if mesh.colors.is_some() || textured {
            let corners = mesh.triangles[hit.mesh_triangle as usize];
            let (bu, bv) = (hit.barycentric.x, hit.barycentric.y);
            let bw = 1.0 - bu - bv;
            if let Some(colors) = &mesh.colors {
                let [i, j, k] =
                    corners.map(|x| colors.get(x as usize).copied().unwrap_or(Vec4::ONE));
                color *= bw * i + bu * j + bv * k;
            }
            if let (Some(tex), Some(uvs)) = (&mesh.material.base_color_texture, &mesh.uvs) {
                let [i, j, k] = corners.map(|x| uvs.get(x as usize).copied().unwrap_or(Vec2::ZERO));
                color *= tex.sample_bilinear(bw * i + bu * j + bv * k);
            }
        }
        lambert(
            color,
            face_normal,
            dir,
            self.config.ambient,
            self.config.headlight,
        )
    }
}

/// Mutable views of one band of [`TILE_H`] image rows of every channel of a [`Frame`].
struct Band<'a> {
    depth_m: &'a mut [f32],
    rgb: &'a mut [[u8; 3]],
    instance_id: &'a mut [u32],
    normals: Option<&'a mut [Vec3]>,
}

/// The pixel rays of one camera, separable: [`Camera::pixel_direction`] of pixel `(u, v)` is
/// `forward + left[u] * y_axis + up[v] * z_axis` (the camera frame's axes in the world), so a
/// frame costs `width + height` divisions instead of two per pixel, and a tile's directions are
/// a few multiply-adds per lane, laid out as the packet wants them. The same values, bit for
/// bit, as `pixel_direction` (the same operations in the same order).
struct PixelRays {
    origin: Vec3,
    /// Camera-frame `y` of every image column.
    left: Vec<f32>,
    /// Camera-frame `z` of every image row.
    up: Vec<f32>,
    /// World-frame camera axes: `[x, y, z][world axis]`.
    axes: [[f32; 3]; 3],
}

impl PixelRays {
    fn new(camera: &Camera) -> Self {
        let i = &camera.intrinsics;
        // As `Intrinsics::pixel_direction`.
        let left = (0..i.width)
            .map(|u| -((u as f32 + 0.5 - i.cx) / i.fx))
            .collect();
        let up = (0..i.height)
            .map(|v| -((v as f32 + 0.5 - i.cy) / i.fy))
            .collect();
        let m = &camera.world_from_camera.matrix3;
        Self {
            origin: camera.position(),
            left,
            up,
            axes: [m.x_axis, m.y_axis, m.z_axis].map(|a| a.to_array()),
        }
    }

    /// The directions of the tile at column `u0`, row `v0` of a band of `rows_here` rows, as
    /// `[x, y, z][lane]`; lanes outside the image repeat the last pixel (their results are
    /// ignored).
    #[inline]
    fn tile(&self, u0: usize, v0: usize, rows_here: usize) -> [[f32; LANES]; 3] {
        let w = self.left.len();
        let cols: [f32; TILE_W] = std::array::from_fn(|du| self.left[(u0 + du).min(w - 1)]);
        let rows: [f32; TILE_H] =
            std::array::from_fn(|dv| self.up[v0 + dv.min(rows_here.saturating_sub(1))]);
        let mut y = [0.0f32; LANES];
        let mut z = [0.0f32; LANES];
        for l in 0..LANES {
            y[l] = cols[l % TILE_W];
            z[l] = rows[l / TILE_W];
        }
        let [x_axis, y_axis, z_axis] = self.axes;
        let mut dir = [[0.0f32; LANES]; 3];
        for (k, out) in dir.iter_mut().enumerate() {
            for l in 0..LANES {
                // `Affine3A::transform_vector3` of `(1, y, z)`: `(x_axis * 1 + y_axis * y) + ...`.
                out[l] = (x_axis[k] + y_axis[k] * y[l]) + z_axis[k] * z[l];
            }
        }
        dir
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Material, Mesh, SceneObject};
    use crate::sensor::camera::Intrinsics;

    /// An axis-aligned box `[lo, hi]` as 12 outward triangles.
    fn cuboid(lo: Vec3, hi: Vec3) -> Mesh {
        let p = |i: u32| {
            Vec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            )
        };
        let positions = (0..8).map(p).collect();
        let triangles = vec![
            [0, 2, 1],
            [1, 2, 3],
            [4, 5, 6],
            [5, 7, 6], // z- / z+
            [0, 1, 4],
            [1, 5, 4],
            [2, 6, 3],
            [3, 6, 7], // y- / y+
            [0, 4, 2],
            [2, 4, 6],
            [1, 3, 5],
            [3, 7, 5], // x- / x+
        ];
        Mesh::new(positions, triangles)
    }

    fn object(id: u32, mesh: Mesh) -> SceneObject {
        SceneObject {
            name: format!("o{id}"),
            label: "wall".into(),
            description: None,
            instance_id: id,
            meshes: vec![mesh],
            ..Default::default()
        }
    }

    /// A wall (front face at x = 3) and a thin plate (front face at x = 2) in front of part of it.
    fn scene() -> Arc<Scene> {
        let wall = cuboid(Vec3::new(3.0, -50.0, -50.0), Vec3::new(3.1, 50.0, 50.0))
            .with_material(Material::from_rgb(0.8, 0.2, 0.4));
        let block = cuboid(Vec3::new(2.0, 0.2, -0.3), Vec3::new(2.00005, 0.6, 0.3))
            .with_material(Material::from_rgb(0.1, 0.9, 0.5));
        Arc::new(Scene::from_objects(vec![object(5, wall), object(7, block)]))
    }

    #[test]
    fn depth_is_planar_distance_and_ids_match() {
        let r = Renderer::with_config(
            scene(),
            RenderConfig {
                with_normals: true,
                ..Default::default()
            },
        );
        let intr = Intrinsics::d435(96, 64);
        for yaw in [0.0f32, 0.4, -0.6] {
            let cam = Camera::from_yaw_pitch(intr, Vec3::ZERO, yaw, 0.1);
            let f = r.render(&cam);
            let mut block_pixels = 0;
            for v in 0..intr.height {
                for u in 0..intr.width {
                    let i = f.index(u, v);
                    let dir = cam.pixel_direction(u, v);
                    // Analytic: where does the pixel ray meet the box front face, else the wall?
                    let tb = 2.0 / dir.x;
                    let pb = tb * dir;
                    let (want_t, want_id) =
                        if (0.2..=0.6).contains(&pb.y) && (-0.3..=0.3).contains(&pb.z) {
                            (tb, 7)
                        } else {
                            (3.0 / dir.x, 5)
                        };
                    // Pixels within a hair of the block's silhouette may go either way.
                    let near_edge = [pb.y - 0.2, pb.y - 0.6, pb.z + 0.3, pb.z - 0.3]
                        .iter()
                        .any(|e| e.abs() < 1e-4);
                    if near_edge {
                        continue;
                    }
                    assert_eq!(f.instance_id[i], want_id, "pixel ({u},{v}) yaw {yaw}");
                    assert!(
                        (f.depth_m[i] - want_t).abs() < 2e-6 * want_t,
                        "{} vs {want_t}",
                        f.depth_m[i]
                    );
                    block_pixels += usize::from(want_id == 7);
                    let n = f.normals.as_ref().unwrap()[i];
                    assert!((n - Vec3::NEG_X).length() < 1e-6);
                }
            }
            if yaw == 0.0 {
                assert!(block_pixels > 20, "block not in view: {block_pixels}");
            }
        }
    }

    #[test]
    fn colour_is_material_times_lambert() {
        let r = Renderer::new(scene());
        let intr = Intrinsics::new(40.0, 40.0, 40.0, 20.0, 80, 40).unwrap();
        let cam = Camera::from_yaw_pitch(intr, Vec3::new(0.0, -5.0, 0.0), 0.0, 0.0);
        let f = r.render(&cam);
        for (u, v) in [(39u32, 19u32), (0, 0), (79, 39), (60, 10)] {
            let dir = cam.pixel_direction(u, v);
            let cos = 1.0 / dir.length();
            let light = 0.3 + 0.7 * cos;
            let want = [0.8f32, 0.2, 0.4].map(|c| ((c * light) * 255.0).round() as u8);
            let got = f.rgb[f.index(u, v)];
            for k in 0..3 {
                assert!(
                    got[k].abs_diff(want[k]) <= 1,
                    "pixel ({u},{v}): {got:?} vs {want:?}"
                );
            }
        }
        // Near the centre the wall is seen head-on: exactly the base colour.
        assert_eq!(f.rgb[f.index(40, 20)], [204, 51, 102]);
    }

    #[test]
    fn texture_and_vertex_colours_multiply_the_base_colour() {
        use crate::math::Vec2;
        use crate::scene::Texture;
        // A quad facing -X at x = 2 spanning y, z in [-1, 1]; UV (0,0) at (y=1, z=1).
        let positions = vec![
            Vec3::new(2.0, 1.0, 1.0),
            Vec3::new(2.0, -1.0, 1.0),
            Vec3::new(2.0, -1.0, -1.0),
            Vec3::new(2.0, 1.0, -1.0),
        ];
        let mut quad = Mesh::new(positions, vec![[0, 2, 1], [0, 3, 2]]);
        quad.uvs = Some(vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(0.0, 1.0),
        ]);
        quad.colors = Some(vec![Vec4::new(1.0, 0.5, 1.0, 1.0); 4]);
        // 2 x 2 texture: left column white, right column (0.2, 0.4, 0.6).
        let tex = Texture {
            width: 2,
            height: 2,
            rgba8: vec![
                255, 255, 255, 255, 51, 102, 153, 255, 255, 255, 255, 255, 51, 102, 153, 255,
            ],
        };
        quad.material = Material {
            base_color: Vec4::new(0.5, 1.0, 1.0, 1.0),
            base_color_texture: Some(Arc::new(tex.clone())),
        };
        let scene = Arc::new(Scene::from_objects(vec![object(3, quad)]));
        let r = Renderer::with_config(
            scene,
            RenderConfig {
                ambient: 1.0,
                headlight: 0.0,
                ..Default::default()
            },
        );
        let intr = Intrinsics::new(20.0, 20.0, 20.0, 20.0, 40, 40).unwrap();
        let cam = Camera::from_yaw_pitch(intr, Vec3::ZERO, 0.0, 0.0);
        let f = r.render(&cam);
        for (u, v) in [(11u32, 20u32), (28, 12), (20, 20), (14, 27)] {
            let p = cam.pixel_direction(u, v) * 2.0; // on the quad (x = 2)
            let uv = Vec2::new((1.0 - p.y) / 2.0, (1.0 - p.z) / 2.0);
            let t = tex.sample_bilinear(uv);
            let want = [0.5 * t.x, 0.5 * t.y, t.z].map(|c| (c * 255.0).round() as u8);
            let got = f.rgb[f.index(u, v)];
            for k in 0..3 {
                assert!(
                    got[k].abs_diff(want[k]) <= 1,
                    "({u},{v}) uv {uv}: {got:?} vs {want:?}"
                );
            }
            assert_eq!(f.instance_id[f.index(u, v)], 3);
        }
    }

    #[test]
    fn misses_are_masked_and_threads_do_not_matter() {
        let r = Renderer::new(scene());
        let intr = Intrinsics::d435(64, 48);
        // Looking away from everything.
        let away = r.render(&Camera::from_yaw_pitch(
            intr,
            Vec3::ZERO,
            std::f32::consts::PI,
            0.0,
        ));
        assert!(away.depth_m.iter().all(|&d| d == 0.0));
        assert!(away.instance_id.iter().all(|&i| i == 0));
        assert!(away.valid_mask().iter().all(|&m| !m));
        let cam = Camera::from_yaw_pitch(intr, Vec3::ZERO, 0.2, 0.0);
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(|| r.render(&cam));
        let two = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap()
            .install(|| r.render(&cam));
        assert_eq!(one, two);
        let mut d = vec![(0.0, 0); intr.pixel_count()];
        r.render_depth_into(&cam, &mut d);
        assert_eq!(d.iter().map(|x| x.0).collect::<Vec<_>>(), one.depth_m);
        // One thread per frame (a vector env) gives the same frame.
        assert_eq!(r.render_serial(&cam), one);
        // An image whose last tile row and column are partial, with normals.
        let r = Renderer::with_config(
            scene(),
            RenderConfig {
                with_normals: true,
                ..Default::default()
            },
        );
        let cam = Camera::from_yaw_pitch(Intrinsics::d435(37, 23), Vec3::ZERO, 0.1, 0.05);
        let f = r.render(&cam);
        assert_eq!(r.render_serial(&cam), f);
        let mut d = vec![(0.0, 0); 37 * 23];
        r.render_depth_into(&cam, &mut d);
        assert_eq!(d.iter().map(|x| x.0).collect::<Vec<_>>(), f.depth_m);
        assert!(
            f.depth_m.iter().all(|&t| t > 0.0),
            "every pixel sees the wall"
        );
    }
}
