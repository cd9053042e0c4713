//! `usanet rollout`: run a policy in an environment and report success, SPL and collisions
//! (through [`usanet::env::rollout_env`]).

use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, ValueEnum};
use usanet::env::{EpisodeSet, NavEnv, RolloutPolicy, rollout_env, rollout_episodes};
use usanet::progress::{Progress, Silent};

use crate::spec_args::SpecArgs;

/// The policy to roll out.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum Policy {
    /// Follows the expert planner's path (the spec's expert source: exact field or USA-Net map).
    Expert,
    /// Uniformly random actions (never stops on purpose).
    Random,
    /// The agent that maps as it goes (`usanet::agent::MappingAgent`): an online USA-Net map
    /// from its own frames (the class sensor as its detector, switched on), frontiers scored
    /// by the map's goal similarity, the goal once the map locates it.
    Mapping,
}

/// Arguments of `usanet rollout`.
#[derive(Args, Debug)]
pub struct RolloutArgs {
    /// Env id (`LangNav-v0` or `usanet/LangNav-v0`, found in $USANET_ENVS_DIR then the shipped
    /// specs) or a spec file (`.toml`).
    #[arg(long)]
    env: String,
    /// Policy.
    #[arg(long, value_enum, default_value = "expert")]
    policy: Policy,
    /// Number of episodes (ignored with --episodes-file).
    #[arg(long, default_value_t = 10)]
    episodes: usize,
    /// Run each episode of this set once, in order (`usanet episodes generate`; Habitat's
    /// gzipped JSON) instead of sampling episodes.
    #[arg(long)]
    episodes_file: Option<PathBuf>,
    /// Seed of episode 0 (episode i uses seed + i; with --episodes-file, for episodes without
    /// a recorded seed); seeds the random policy.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    // --envs-dir, --scene, --scene-name.
    #[command(flatten)]
    spec: SpecArgs,
    /// The expert plans on the exact scene (the oracle) instead of the spec's source (by
    /// default the scene's USA-Net map).
    #[arg(long)]
    oracle: bool,
    /// The expert plans on this map folder (`usanet train`'s, of the env's scene) instead of
    /// training and caching one.
    #[arg(long, conflicts_with = "oracle")]
    map: Option<PathBuf>,
    /// With `--policy mapping`: a JSON file of `usanet::agent::MappingAgentConfig` (fields
    /// not given keep their defaults).
    #[arg(long)]
    mapping_config: Option<PathBuf>,
    /// With `--policy mapping`: write top views of the first episode's map as it grows
    /// (`map-step-<n>.png` after steps 25, 100, 200, 300, 400 and at its end) to this folder.
    #[arg(long)]
    pictures: Option<PathBuf>,
    /// For a houses env (`[scene.houses]`): draw houses of this split (`train`, `val`,
    /// `test`) instead of the spec's.
    #[arg(long)]
    split: Option<String>,
    /// Print the JSON report only, with per-episode rows.
    #[arg(long)]
    json: bool,
}

/// Runs the rollout.
pub fn run(args: RolloutArgs) -> anyhow::Result<()> {
    let mut spec = args.spec.find(&args.env)?;
    if args.oracle {
        spec.expert.source = usanet::env::ExpertSource::GroundTruth;
    }
    if let Some(map) = &args.map {
        spec.expert.source = usanet::env::ExpertSource::Map;
        spec.expert.map_dir = Some(map.clone());
    }
    if let Some(split) = &args.split {
        let houses =
            spec.scene.houses.as_mut().with_context(|| {
                format!("--split {split}: env `{}` has no [scene.houses]", spec.id)
            })?;
        houses.split = usanet::env::HouseSplit::from_name(split, &spec.id)?;
    }
    if let Some(w) = usanet::env::encoder_warning(&spec.id, &spec.encoder) {
        eprintln!("warning: {w}");
    }
    if matches!(args.policy, Policy::Mapping) {
        return run_mapping(&args, spec);
    }
    let mut env = NavEnv::new(spec).context("building the env")?;
    if !args.json && matches!(args.policy, Policy::Expert) {
        eprintln!("expert: {}", env.expert_planner_name());
    }
    let bars = crate::progress::Bars::new();
    let bar: &dyn Progress = if args.json { &Silent } else { &bars };
    bar.begin("episodes", Some(args.episodes as u64));
    let policy = match args.policy {
        Policy::Expert => RolloutPolicy::Expert,
        Policy::Random => RolloutPolicy::Random,
        Policy::Mapping => anyhow::bail!("the mapping policy runs in run_mapping"),
    };
    let mut report = match &args.episodes_file {
        Some(file) => {
            let set = EpisodeSet::read(file)?;
            rollout_episodes(&mut env, policy, &set, args.seed, bar)?
        }
        None => rollout_env(&mut env, policy, args.episodes, args.seed, bar)?,
    };
    bar.end();
    if let (false, Some(entry)) = (args.json, env.context().map_cache()) {
        eprintln!(
            "{} the USA-Net map {} ({})",
            if args.map.is_some() {
                "planned on"
            } else if entry.reused {
                "reused the cached"
            } else {
                "trained and cached"
            },
            entry.key,
            entry.dir.display()
        );
    }
    if !args.json {
        // The summary only: rows are in the --json output.
        report.rows.clear();
    }
    println!("{}", serde_json::to_string_pretty(&report)?);
    Ok(())
}

/// `--policy mapping`: the agent's rollout, its map quality and its time per step.
fn run_mapping(args: &RolloutArgs, mut spec: usanet::env::EnvSpec) -> anyhow::Result<()> {
    if args.episodes_file.is_some() {
        anyhow::bail!("--policy mapping samples its episodes: --episodes-file is not supported");
    }
    spec.sensor.class = true;
    let config: usanet::agent::MappingAgentConfig = match &args.mapping_config {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading {}", path.display()))?;
            serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?
        }
        None => usanet::agent::MappingAgentConfig::default().with_seed(args.seed),
    };
    let encoder = usanet::env::encoder_for(&spec.id, &spec.encoder)?;
    let mut env = NavEnv::new(spec).context("building the env")?;
    let bars = crate::progress::Bars::new();
    let bar: &dyn Progress = if args.json { &Silent } else { &bars };
    bar.begin("episodes", Some(args.episodes as u64));
    let pictures = match &args.pictures {
        Some(dir) => {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
            Some(usanet::agent::Pictures {
                dir: dir.clone(),
                steps: vec![25, 100, 200, 300, 400],
            })
        }
        None => None,
    };
    let mut report = usanet::agent::rollout_mapping_with_pictures(
        &mut env,
        &config,
        encoder,
        args.episodes,
        args.seed,
        bar,
        pictures.as_ref(),
    )?;
    bar.end();
    if !args.json {
        report.rollout.rows.clear();
        report.episodes.clear();
    }
    println!("{}", serde_json::to_string_pretty(&report)?);
    Ok(())
}
