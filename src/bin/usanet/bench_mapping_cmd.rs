//! `usanet bench mapping`: wall time per env step of the mapping agent (env step and render,
//! the online map's carving and training, classification, planning) on a fixed number of
//! threads.

use anyhow::Context;
use clap::Args;
use usanet::agent::{MappingAgentConfig, rollout_mapping};
use usanet::env::NavEnv;

use crate::spec_args::SpecArgs;

/// Arguments of `usanet bench mapping`.
#[derive(Args, Debug)]
pub struct BenchMappingArgs {
    /// Env id or spec file.
    #[arg(long, default_value = "LangNavHouses-v0")]
    env: String,
    /// For a houses env: the split houses are drawn from.
    #[arg(long, default_value = "test")]
    split: String,
    /// Seed of episode 0 (episode i uses seed + i).
    #[arg(long, default_value_t = 33100)]
    seed: u64,
    /// Episodes timed.
    #[arg(long, default_value_t = 3)]
    episodes: usize,
    /// Worker threads (the rayon pool everything runs on).
    #[arg(long, default_value_t = 2)]
    threads: usize,
    // --envs-dir, --scene, --scene-name.
    #[command(flatten)]
    spec: SpecArgs,
}

/// Runs the benchmark and prints a JSON summary.
pub fn bench(args: BenchMappingArgs) -> anyhow::Result<()> {
    if args.threads == 0 || args.episodes == 0 {
        anyhow::bail!("--threads and --episodes must be >= 1");
    }
    let mut spec = args.spec.find(&args.env)?;
    if let Some(houses) = spec.scene.houses.as_mut() {
        houses.split = usanet::env::HouseSplit::from_name(&args.split, &spec.id)?;
    }
    spec.sensor.class = true;
    let encoder = usanet::env::encoder_for(&spec.id, &spec.encoder)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads)
        .build()?;
    let report = pool.install(|| -> anyhow::Result<_> {
        let mut env = NavEnv::new(spec).context("building the env")?;
        let config = MappingAgentConfig::default().with_seed(args.seed);
        Ok(rollout_mapping(
            &mut env,
            &config,
            encoder,
            args.episodes,
            args.seed,
            &usanet::progress::Silent,
        )?)
    })?;
    let steps: u64 = report.episodes.iter().map(|e| e.agent_timings.steps).sum();
    let sum = |f: &dyn Fn(&usanet::agent::AgentTimings) -> f64| {
        report
            .episodes
            .iter()
            .map(|e| f(&e.agent_timings))
            .sum::<f64>()
            / steps.max(1) as f64
    };
    let (frame, train, classify, plan) = (
        sum(&|t| t.frame_ms),
        sum(&|t| t.train_ms),
        sum(&|t| t.classify_ms),
        sum(&|t| t.plan_ms),
    );
    let summary = serde_json::json!({
        "env": report.rollout.env,
        "threads": args.threads,
        "episodes": args.episodes,
        "steps": steps,
        "ms_per_step": report.ms_per_step,
        "agent_ms_per_step": {
            "frame_and_carving": frame,
            "training": train,
            "classification": classify,
            "planning": plan,
        },
        "env_and_rest_ms_per_step": report.ms_per_step - (frame + train + classify + plan),
        "success": report.rollout.success,
    });
    println!("{}", serde_json::to_string_pretty(&summary)?);
    Ok(())
}
