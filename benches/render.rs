//! Renderer benchmarks: BVH build, first-hit depth frames and full RGB-D + id frames on a
//! synthetic apartment-like scene of ~200k triangles (a room of boxes and 18 UV spheres, like
//! the Embree anchor's scene in `../shared/anchors/`).
//!
//! Run with: `cargo bench -p usanet-benches --bench render` (add `-- depth` to filter). For the like-for-like
//! comparison with Embree on the anchor scene use `usanet bench render` (see BENCHMARKS.md).

#![allow(clippy::unwrap_used)] // a benchmark: a failed set-up should abort loudly

use std::hint::black_box;
use std::sync::Arc;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use usanet::math::Vec3;
use usanet::scene::{Material, Mesh, Scene, SceneObject};
use usanet::sensor::{Camera, Intrinsics, Ray, RayCaster, Renderer};

/// An axis-aligned box as 12 triangles.
fn cuboid(lo: Vec3, hi: Vec3) -> Mesh {
    let p = |i: u32| {
        Vec3::new(
            if i & 1 == 0 { lo.x } else { hi.x },
            if i & 2 == 0 { lo.y } else { hi.y },
            if i & 4 == 0 { lo.z } else { hi.z },
        )
    };
    let triangles = vec![
        [0, 2, 1],
        [1, 2, 3],
        [4, 5, 6],
        [5, 7, 6],
        [0, 1, 4],
        [1, 5, 4],
        [2, 6, 3],
        [3, 6, 7],
        [0, 4, 2],
        [2, 4, 6],
        [1, 3, 5],
        [3, 7, 5],
    ];
    Mesh::new((0..8).map(p).collect(), triangles)
}

/// A UV sphere with `n_lat` bands and `2 n_lat` longitudes.
fn sphere(c: Vec3, r: f32, n_lat: u32) -> Mesh {
    let n_lon = 2 * n_lat;
    let mut positions = Vec::new();
    for i in 0..=n_lat {
        let th = std::f32::consts::PI * i as f32 / n_lat as f32;
        for j in 0..n_lon {
            let ph = std::f32::consts::TAU * j as f32 / n_lon as f32;
            positions.push(c + r * Vec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()));
        }
    }
    let mut triangles = Vec::new();
    for i in 0..n_lat {
        for j in 0..n_lon {
            let a = i * n_lon + j;
            let b = i * n_lon + (j + 1) % n_lon;
            let (c2, d) = (a + n_lon, b + n_lon);
            if i > 0 {
                triangles.push([a, c2, b]);
            }
            if i + 1 < n_lat {
                triangles.push([b, c2, d]);
            }
        }
    }
    Mesh::new(positions, triangles)
}

fn scene() -> Arc<Scene> {
    let mut objects = Vec::new();
    let mut add = |mesh: Mesh| {
        let id = objects.len() as u32 + 1;
        objects.push(SceneObject {
            name: format!("o{id}"),
            label: "thing".into(),
            description: None,
            instance_id: id,
            meshes: vec![mesh.with_material(Material::from_rgb(0.3 + 0.01 * id as f32, 0.5, 0.7))],
            ..Default::default()
        });
    };
    add(cuboid(
        Vec3::new(-0.1, -0.1, -0.1),
        Vec3::new(10.1, 8.1, 0.0),
    ));
    add(cuboid(
        Vec3::new(-0.1, -0.1, 2.6),
        Vec3::new(10.1, 8.1, 2.7),
    ));
    add(cuboid(Vec3::new(-0.1, -0.1, 0.0), Vec3::new(0.0, 8.1, 2.6)));
    add(cuboid(
        Vec3::new(10.0, -0.1, 0.0),
        Vec3::new(10.1, 8.1, 2.6),
    ));
    add(cuboid(
        Vec3::new(-0.1, -0.1, 0.0),
        Vec3::new(10.1, 0.0, 2.6),
    ));
    add(cuboid(Vec3::new(-0.1, 8.0, 0.0), Vec3::new(10.1, 8.1, 2.6)));
    for k in 0..30 {
        let x = 0.5 + (k % 6) as f32 * 1.7;
        let y = 0.5 + (k / 6) as f32 * 1.6;
        add(cuboid(
            Vec3::new(x, y, 0.0),
            Vec3::new(x + 0.6, y + 0.5, 0.4 + 0.05 * k as f32),
        ));
    }
    for k in 0..18 {
        let c = Vec3::new(
            1.0 + (k % 6) as f32 * 1.6,
            1.2 + (k / 6) as f32 * 2.5,
            0.8 + 0.05 * k as f32,
        );
        add(sphere(c, 0.2 + 0.02 * k as f32, 52));
    }
    Arc::new(Scene::from_objects(objects))
}

fn cameras(intr: Intrinsics) -> Vec<Camera> {
    (0..12)
        .map(|k| {
            let p = Vec3::new(2.0 + (k % 4) as f32 * 2.0, 2.0 + (k / 4) as f32 * 2.0, 1.31);
            Camera::from_yaw_pitch(intr, p, k as f32 * 0.9, -0.1)
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let scene = scene();
    let mut g = c.benchmark_group("bvh_build");
    g.sample_size(10);
    g.throughput(Throughput::Elements(scene.triangle_count() as u64));
    g.bench_function("build_200k_tris", |b| {
        b.iter(|| black_box(RayCaster::new(&scene)))
    });
    g.finish();

    let renderer = Renderer::new(scene.clone());
    for (name, w, h) in [
        ("small_128x128", 128u32, 128u32),
        ("medium_160x120", 160, 120),
        ("large_640x480", 640, 480),
    ] {
        let intr = Intrinsics::new(
            0.5 * w as f32,
            0.5 * w as f32,
            0.5 * w as f32,
            0.5 * h as f32,
            w,
            h,
        )
        .unwrap();
        let cams = cameras(intr);
        let mut g = c.benchmark_group(format!("render_{name}"));
        g.sample_size(10);
        g.throughput(Throughput::Elements(
            (cams.len() * intr.pixel_count()) as u64,
        ));
        let mut out = vec![(0.0f32, 0u32); intr.pixel_count()];
        g.bench_function("depth_first_hit", |b| {
            b.iter(|| {
                for cam in &cams {
                    renderer.render_depth_into(cam, &mut out);
                }
                black_box(&out);
            })
        });
        g.bench_function("full_rgbd_ids", |b| {
            b.iter(|| {
                for cam in &cams {
                    black_box(renderer.render(cam));
                }
            })
        });
        g.finish();
    }

    // Scattered single rays (no packet coherence).
    let caster = renderer.caster();
    let rays: Vec<Ray> = (0..10_000)
        .map(|i| {
            let f = i as f32;
            Ray::new(
                Vec3::new(5.0, 4.0, 1.3),
                Vec3::new(
                    (f * 0.618).sin(),
                    (f * 0.377).cos(),
                    (f * 0.211).sin() * 0.5,
                ),
            )
        })
        .collect();
    let mut g = c.benchmark_group("single_rays");
    g.throughput(Throughput::Elements(rays.len() as u64));
    g.bench_function("cast_10k_scattered", |b| {
        b.iter(|| {
            for r in &rays {
                black_box(caster.cast(r));
            }
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
