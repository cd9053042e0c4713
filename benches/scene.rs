//! Scene loading and world building on the largest shipped scene.
//!
//! Run with: `cargo bench -p usanet-benches --bench scene`
//!
//! Measures, on the shipped scene with the most triangles (`assets/*/`):
//! - `load`: `load_scene` of its Habitat dataset (JSON, GLBs, transforms);
//! - `physics`: building the rapier world (`PhysicsScene::new`, one trimesh collider per object);
//! - `ground_truth`: building the exact-distance BVH (`GroundTruth::new`);
//! - `distance_1k`: 1,000 exact distance queries.

use std::path::PathBuf;

use criterion::{Criterion, criterion_group, criterion_main};
use usanet::math::Vec3;
use usanet::physics::{PhysicsScene, RobotConfig};
use usanet::scene::{GroundTruth, Scene, load_scene};

fn largest_shipped_scene() -> Option<(PathBuf, Scene)> {
    let assets = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets");
    let mut best: Option<(PathBuf, Scene)> = None;
    for entry in std::fs::read_dir(&assets).ok()?.flatten() {
        let Ok(files) = std::fs::read_dir(entry.path()) else {
            continue;
        };
        for f in files.flatten() {
            let p = f.path();
            if !p.to_string_lossy().ends_with(".scene_dataset_config.json") {
                continue;
            }
            if let Ok(scene) = load_scene(&p, None)
                && best
                    .as_ref()
                    .is_none_or(|(_, b)| scene.triangle_count() > b.triangle_count())
            {
                best = Some((p, scene));
            }
        }
    }
    best
}

fn bench(c: &mut Criterion) {
    let Some((path, scene)) = largest_shipped_scene() else {
        eprintln!("no shipped scene under assets/: nothing to bench");
        return;
    };
    eprintln!(
        "scene {}: {} objects, {} triangles",
        path.display(),
        scene.objects.len(),
        scene.triangle_count()
    );
    let mut g = c.benchmark_group("scene");
    g.sample_size(20);
    g.bench_function("load", |b| {
        b.iter(|| load_scene(&path, None).map(|s| s.objects.len()))
    });
    g.bench_function("physics", |b| {
        b.iter(|| PhysicsScene::new(&scene, RobotConfig::default()).map(|p| p.floor_z()))
    });
    g.bench_function("ground_truth", |b| {
        b.iter(|| GroundTruth::new(&scene).map(|g| g.floor_z()))
    });
    if let Ok(gt) = GroundTruth::new(&scene) {
        let (lo, hi) = gt.bounds();
        let points: Vec<Vec3> = (0..1000u32)
            .map(|i| {
                let f = |k: u32| {
                    (i.wrapping_mul(2654435761)
                        .wrapping_add(k.wrapping_mul(40503))
                        % 1000) as f32
                        / 1000.0
                };
                lo + (hi - lo) * Vec3::new(f(1), f(7), f(13))
            })
            .collect();
        g.bench_function("distance_1k", |b| {
            b.iter(|| {
                points
                    .iter()
                    .map(|p| gt.distance(*p).signed_distance_m)
                    .sum::<f32>()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
