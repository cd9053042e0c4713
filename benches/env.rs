//! Environment steps/s at 128x128 RGB-D: one `NavEnv`, and `VecEnv` with 1, 2, 8, 32 envs
//! (LangNav-v0, apartment, discrete turn/forward actions, auto-reset).
//!
//! Run with: `cargo bench --bench env` (throughput is reported as elements = env steps).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use usanet::env::{Action, DiscreteAction, EnvSpec, NavEnv, ResetOptions, SceneContext, VecEnv};

fn action(k: usize) -> Action {
    // Forward, forward, left: never stops, so episodes run to truncation.
    Action::Discrete(if k % 3 == 2 {
        DiscreteAction::TurnLeft
    } else {
        DiscreteAction::MoveForward
    })
}

fn bench_env(c: &mut Criterion) {
    let Ok(spec) = EnvSpec::find("LangNav-v0", &EnvSpec::shipped_dir()) else {
        eprintln!("SKIPPED: envs/LangNav-v0.toml not found");
        return;
    };
    let Ok(ctx) = SceneContext::from_spec(&spec) else {
        eprintln!("SKIPPED: the apartment scene did not load");
        return;
    };
    let Ok(enc) = usanet::env::default_encoder() else {
        eprintln!("SKIPPED: no encoder");
        return;
    };
    let mut group = c.benchmark_group("env_128x128");
    group.sample_size(10);
    group.measurement_time(std::time::Duration::from_secs(4));

    let mut env = NavEnv::with_context(spec.clone(), ctx.clone(), enc.clone());
    let _ = env.reset(Some(0), &ResetOptions::default());
    let mut k = 0usize;
    group.throughput(Throughput::Elements(1));
    group.bench_function("nav_env_step", |b| {
        b.iter(|| {
            k += 1;
            match env.step(&action(k)) {
                Ok(s) if !(s.terminated || s.truncated) => {}
                _ => {
                    let _ = env.reset(None, &ResetOptions::default());
                }
            }
        })
    });

    for n in [1usize, 2, 8, 32] {
        let mut vec = VecEnv::with_context(spec.clone(), ctx.clone(), enc.clone(), n);
        let _ = vec.reset(Some(0));
        let mut k = 0usize;
        group.throughput(Throughput::Elements(n as u64));
        group.bench_function(format!("vec_env_step_{n}"), |b| {
            b.iter(|| {
                k += 1;
                let actions = vec![action(k); n];
                let _ = vec.step(&actions);
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_env);
criterion_main!(benches);
