//! Map training: one train step per encoding (positional 4x256 as the JAX anchor, hash grid
//! 3x128), batch sampling + nearest-neighbour targets, k-d tree build and queries.
//!
//! Run with: `cargo bench -p usanet-benches --bench map` (needs `assets/apartment`; the train-step and
//! batch benches skip with a message when it is missing). Hashed text embeddings stand in
//! for MiniLM (the encoder does not enter a step).

use std::path::Path;
use std::sync::Arc;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use usanet::embed::HashedConfig;
use usanet::map::{BiasTable, InMemoryData, KdTree, MapConfig, Trainer, sample_batch};
use usanet::math::Vec3;
use usanet::scene::load_scene;
use usanet::sensor::CaptureConfig;

/// The apartment captured as `usanet train` does (160x120, pitch -20 deg, noise realsense).
fn apartment() -> Option<InMemoryData> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join("assets/apartment/apartment_1.scene_dataset_config.json");
    let scene = load_scene(&path, None).ok()?;
    InMemoryData::capture(
        Arc::new(scene),
        path.display().to_string(),
        &CaptureConfig::default(),
        &usanet::progress::Silent,
    )
    .ok()
}

fn bench_kd(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    // A batch cloud: 16 frames x 4096 points in an apartment-sized box.
    let cloud: Vec<Vec3> = (0..16 * 4096)
        .map(|_| Vec3::new(rng.random(), rng.random(), rng.random()) * Vec3::new(10.0, 8.0, 2.5))
        .collect();
    let queries: Vec<Vec3> = (0..4096)
        .map(|_| Vec3::new(rng.random(), rng.random(), rng.random()) * Vec3::new(10.0, 8.0, 2.5))
        .collect();
    let mut g = c.benchmark_group("kd_tree");
    g.sample_size(20);
    g.throughput(Throughput::Elements(cloud.len() as u64));
    g.bench_function("build_65k", |b| b.iter(|| KdTree::new(&cloud)));
    let tree = KdTree::new(&cloud);
    g.throughput(Throughput::Elements(queries.len() as u64));
    g.bench_function("nearest_4096_in_65k", |b| {
        b.iter(|| queries.iter().filter_map(|q| tree.nearest(*q)).count())
    });
    g.finish();
}

fn bench_training(c: &mut Criterion) {
    let Some(data) = apartment() else {
        eprintln!("SKIPPED: assets/apartment did not load");
        return;
    };
    let Ok(enc) = HashedConfig::default().init() else {
        eprintln!("SKIPPED: no hashed encoder");
        return;
    };
    let mut g = c.benchmark_group("map_training");
    g.sample_size(10);
    g.measurement_time(std::time::Duration::from_secs(8));
    let config = MapConfig::default();
    let ids = |id: u32| id;
    let mut step = 0u64;
    g.bench_function("sample_batch_and_targets_4096", |b| {
        b.iter(|| {
            step += 1;
            sample_batch(&data, &config, step, &BiasTable::none(), &ids, None)
        })
    });
    for (name, config) in [
        ("train_step_positional_4x256", MapConfig::usa_net()),
        ("train_step_hash_grid_3x128", MapConfig::default()),
    ] {
        let Ok(mut t) = Trainer::new(config, &data, &enc) else {
            eprintln!("SKIPPED: {name}: trainer failed");
            continue;
        };
        g.bench_function(name, |b| b.iter(|| t.step(&data).map(|s| s.loss)));
    }
    g.finish();
}

criterion_group!(benches, bench_kd, bench_training);
criterion_main!(benches);
