//! `usanet demos`: expert demonstrations for imitation learning (through
//! [`usanet::env::record_demonstrations`]).

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use usanet::env::{EpisodeSet, HouseSplit, NavEnv, record_demonstrations};
use usanet::progress::Progress;

use crate::spec_args::SpecArgs;

/// Arguments of `usanet demos`.
#[derive(Args, Debug)]
pub struct DemosArgs {
    /// Env id (`LangNavHouses-v0`, `LangNav-v0`, ...) or a spec file (`.toml`).
    #[arg(long)]
    env: String,
    /// The house split of a `[scene.houses]` env: `train`, `val` or `test` [default: the
    /// spec's, `train`].
    #[arg(long)]
    split: Option<String>,
    /// Number of episodes, drawn by the env's reset sampling (episode i is what
    /// `reset(seed + i)` starts; ignored with --episodes-file).
    #[arg(long, default_value_t = 20)]
    count: usize,
    /// Record on the episodes of this set instead (`usanet episodes generate | houses`).
    #[arg(long)]
    episodes_file: Option<PathBuf>,
    /// Seed of episode 0.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// The expert plans on the exact scene (the oracle) instead of the spec's source.
    #[arg(long)]
    oracle: bool,
    /// Output file (`*.json.gz`): episodes, actions and true poses, written atomically.
    #[arg(long)]
    out: PathBuf,
    /// Also store the observations, re-rendered by replaying each demonstration, as
    /// `DIR/<i>/<t>_rgb.png` and `<t>_depth.png` (16-bit millimetres).
    #[arg(long, value_name = "DIR")]
    observations: Option<PathBuf>,
    // --envs-dir, --scene, --scene-name.
    #[command(flatten)]
    spec: SpecArgs,
}

/// Runs `usanet demos`.
pub fn run(args: DemosArgs) -> anyhow::Result<()> {
    let mut spec = args.spec.find(&args.env)?;
    spec.task.episodes_file = None;
    if args.oracle {
        spec.expert.source = usanet::env::ExpertSource::GroundTruth;
    }
    if let Some(name) = &args.split {
        let id = spec.id.clone();
        let houses = spec.scene.houses.as_mut().with_context(|| {
            format!("--split {name}: env `{id}` has no [scene.houses] (no house splits)")
        })?;
        houses.split = HouseSplit::from_name(name, &id)?;
    }
    let mut env = NavEnv::new(spec).context("building the env")?;
    eprintln!("expert: {}", env.expert_planner_name());
    let set = match &args.episodes_file {
        Some(file) => EpisodeSet::read(file)?,
        None => EpisodeSet::generate(&mut env, args.count, args.seed)?,
    };
    let bars = crate::progress::Bars::new();
    bars.begin("demonstrations", Some(set.len() as u64));
    let demos = record_demonstrations(&mut env, &set, args.seed, &mut |_, _, _| Ok(()), &bars)?;
    bars.end();
    demos.write(&args.out)?;
    let n = demos.demonstrations.len().max(1) as f64;
    let success = demos.demonstrations.iter().filter(|d| d.success).count() as f64 / n;
    let steps: usize = demos.demonstrations.iter().map(|d| d.actions.len()).sum();
    println!(
        "{} demonstrations ({steps} steps, expert success {success:.3}) -> {}",
        demos.demonstrations.len(),
        args.out.display()
    );
    if let Some(dir) = &args.observations {
        let written = demos.write_observations(&mut env, dir)?;
        println!("{written} observations -> {}", dir.display());
    }
    Ok(())
}
