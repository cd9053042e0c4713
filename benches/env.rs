//! Environment steps/s at 128x128 RGB-D: one `NavEnv`, and `VecEnv` with 1, 2, 8, 32 envs
//! (LangNav-v0, apartment, discrete turn/forward actions, auto-reset), with the renderer alone
//! (`render_only`, one 128x128 frame) as the baseline of the same run.
//!
//! Run with: `cargo bench -p usanet-benches --bench env` (throughput is reported as elements = env steps).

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

    // Baseline in the same run: the renderer alone at the env's first pose (the floor of a step).
    let mut env = NavEnv::with_context(spec.clone(), ctx.clone(), enc.clone());
    let _ = env.reset(Some(0), &ResetOptions::default());
    if let Some(p) = env.pose() {
        let intr = usanet::sensor::Intrinsics::d435(spec.sensor.width, spec.sensor.height);
        let cam = usanet::sensor::Camera::stretch_head(
            intr,
            p.x,
            p.y,
            ctx.floor_z(),
            p.yaw,
            spec.sensor.pitch_deg.to_radians(),
        );
        group.throughput(Throughput::Elements(1));
        group.bench_function("render_only", |b| {
            b.iter(|| std::hint::black_box(ctx.renderer().render(&cam)))
        });
    }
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

/// Process CPU seconds (user + system) from `/proc/self/stat` (Linux; 10 ms ticks), or `None`.
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let rest = stat.rsplit_once(')')?.1;
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

/// Steps per CPU-second for `VecEnv`s of 1, 2, 8, 32 envs: a load-independent figure on a shared
/// machine (times the core count = the quiet-machine ceiling). Printed, not a criterion bench.
fn cpu_time_per_step(_c: &mut Criterion) {
    let Ok(spec) = EnvSpec::find("LangNav-v0", &EnvSpec::shipped_dir()) else {
        return;
    };
    let (Ok(ctx), Ok(enc)) = (
        SceneContext::from_spec(&spec),
        usanet::env::default_encoder(),
    ) else {
        return;
    };
    for n in [1usize, 2, 8, 32] {
        let mut vec = VecEnv::with_context(spec.clone(), ctx.clone(), enc.clone(), n);
        let _ = vec.reset(Some(0));
        let steps = (600 / n).max(20);
        let (Some(c0), t0) = (cpu_seconds(), std::time::Instant::now()) else {
            return;
        };
        for k in 0..steps {
            let _ = vec.step(&vec![action(k); n]);
        }
        let wall = t0.elapsed().as_secs_f64();
        let cpu = cpu_seconds().unwrap_or(c0) - c0;
        let total = (steps * n) as f64;
        println!(
            "cpu_time vec_env_step_{n}: {:.0} steps per CPU-second, {:.0} steps/s wall ({} steps)",
            total / cpu.max(1e-9),
            total / wall,
            steps * n
        );
    }
}

criterion_group!(benches, bench_env, cpu_time_per_step);
criterion_main!(benches);
