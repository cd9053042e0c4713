//! Procedural scene generation and dataset writing.
//!
//! Run with: `cargo bench -p usanet-benches --bench scene_generate`
//!
//! Sizes: SMALL = kitchen (2 rooms), MEDIUM = apartment (4-5 rooms), LARGE = office (3-4 rooms,
//! most objects).

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use usanet::scene::generate::{GeneratorConfig, Preset, generate, write_dataset};

fn bench(c: &mut Criterion) {
    for (size, preset, seed) in [
        ("SMALL", Preset::Kitchen, 2),
        ("MEDIUM", Preset::Apartment, 1),
        ("LARGE", Preset::Office, 1),
    ] {
        let config = GeneratorConfig::new(preset, seed);
        c.bench_function(&format!("generate/{size}/{preset}_{seed}"), |b| {
            b.iter(|| generate(black_box(&config)).map(|g| g.objects.len()))
        });
        let scene = match generate(&config) {
            Ok(s) => s,
            Err(e) => panic!("{e}"),
        };
        c.bench_function(&format!("write_dataset/{size}/{preset}_{seed}"), |b| {
            b.iter(|| {
                let dir = tempfile::tempdir().map_err(|e| e.to_string())?;
                write_dataset(
                    black_box(&scene),
                    dir.path(),
                    false,
                    &usanet::progress::Silent,
                )
                .map_err(|e| e.to_string())
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
