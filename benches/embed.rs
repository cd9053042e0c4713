//! Text-encoder throughput: a single goal query and batches of object labels.
//!
//! Run with: `cargo bench -p usanet-benches --bench embed` (one core: `taskset -c 0 cargo bench -p usanet-benches --bench embed`).
//! The MiniLM groups need the model files (`usanet models fetch`), the MPNet group its own
//! (`usanet models fetch --model mpnet`); without them only the hashed encoder is measured.
#![allow(clippy::unwrap_used)]

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use usanet::embed::{
    CachedEmbedder, Embedder, HashedConfig, MiniLm, MiniLmConfig, ModelFiles, Mpnet, MpnetConfig,
};

const QUERY: &str = "go open the brown cabinet over the sink";

/// Object labels as a scene produces them (SMALL = 10, MEDIUM = 32, LARGE = 128 by repetition
/// with a suffix so that every text differs).
fn labels(n: usize) -> Vec<String> {
    const BASE: [&str; 16] = [
        "fridge",
        "kitchen sink",
        "sofa",
        "couch",
        "chair",
        "closet",
        "jacket",
        "bed",
        "television",
        "dining table",
        "potted plant",
        "bookshelf",
        "microwave",
        "toilet",
        "bathtub",
        "desk lamp",
    ];
    (0..n)
        .map(|i| {
            let base = BASE[i % BASE.len()];
            if i < BASE.len() {
                base.to_string()
            } else {
                format!("{base} {}", i / BASE.len())
            }
        })
        .collect()
}

fn bench_encoder(c: &mut Criterion, name: &str, enc: &dyn Embedder) {
    let mut g = c.benchmark_group(name);
    g.throughput(Throughput::Elements(1));
    g.bench_function("single_query", |b| {
        b.iter(|| enc.embed(black_box(QUERY)).unwrap())
    });
    for n in [10usize, 32, 128] {
        let owned = labels(n);
        let texts: Vec<&str> = owned.iter().map(String::as_str).collect();
        g.throughput(Throughput::Elements(n as u64));
        g.bench_with_input(BenchmarkId::new("labels_batch", n), &texts, |b, t| {
            b.iter(|| enc.embed_batch(black_box(t)).unwrap())
        });
        if n == 10 {
            g.bench_with_input(BenchmarkId::new("labels_one_by_one", n), &texts, |b, t| {
                b.iter(|| {
                    for x in t {
                        black_box(enc.embed(black_box(x)).unwrap());
                    }
                })
            });
        }
    }
    g.finish();
}

fn benches(c: &mut Criterion) {
    let hashed = HashedConfig::default().init().unwrap();
    bench_encoder(c, "hashed", &hashed);

    let mpnet_config = MpnetConfig::default();
    let mpnet_files = mpnet_config.model_files().unwrap();
    if mpnet_files.is_complete() {
        let mpnet = Mpnet::load(&mpnet_files, &mpnet_config).unwrap();
        bench_encoder(c, "mpnet", &mpnet);
    } else {
        eprintln!(
            "SKIPPED MPNet benches: model files missing (`usanet models fetch --model mpnet`)"
        );
    }

    let files = ModelFiles::locate().unwrap();
    if !files.is_complete() {
        eprintln!("SKIPPED MiniLM benches: model files missing (run `usanet models fetch`)");
        return;
    }
    let minilm = MiniLm::load(&files, &MiniLmConfig::default()).unwrap();
    bench_encoder(c, "minilm", &minilm);

    let cached = CachedEmbedder::new(minilm);
    let owned = labels(32);
    let texts: Vec<&str> = owned.iter().map(String::as_str).collect();
    cached.embed_batch(&texts).unwrap();
    let mut g = c.benchmark_group("minilm_cached");
    g.throughput(Throughput::Elements(32));
    g.bench_function("labels_hit_32", |b| {
        b.iter(|| cached.embed_batch(black_box(&texts)).unwrap())
    });
    g.finish();
}

criterion_group! {
    name = embed;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(4));
    targets = benches
}
criterion_main!(embed);
