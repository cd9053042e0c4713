//! `usanet rollout`: run a policy in an environment and report success, SPL and collisions.

use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use usanet::env::{
    Action, ActionMode, DiscreteAction, EnvSpec, NavEnv, ResetOptions, expert_action,
};

/// The policy to roll out.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum Policy {
    /// Follows the grid plan over the exact scene field (USA-Net map once it lands).
    Expert,
    /// Uniformly random actions (never stops on purpose).
    Random,
}

/// Arguments of `usanet rollout`.
#[derive(Args, Debug)]
pub struct RolloutArgs {
    /// Env id (`LangNav-v0` or `usanet/LangNav-v0`).
    #[arg(long)]
    env: String,
    /// Policy.
    #[arg(long, value_enum, default_value = "expert")]
    policy: Policy,
    /// Number of episodes.
    #[arg(long, default_value_t = 10)]
    episodes: u32,
    /// Seed of episode 0 (episode i uses seed + i).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Directory of the env specs.
    #[arg(long)]
    envs_dir: Option<PathBuf>,
    /// Scene path for envs without one (e.g. LangNavCustom-v0).
    #[arg(long)]
    scene: Option<PathBuf>,
    /// Print JSON only.
    #[arg(long)]
    json: bool,
}

/// Runs the rollout.
pub fn run(args: RolloutArgs) -> anyhow::Result<()> {
    let dir = args.envs_dir.clone().unwrap_or_else(EnvSpec::shipped_dir);
    let mut spec = EnvSpec::find(&args.env, &dir)?;
    if let Some(scene) = &args.scene {
        spec = spec.with_scene(scene.clone(), None);
    }
    let mode = spec.action_mode;
    let motion = spec.motion;
    let success_m = spec.task.success_distance_m;
    let mut env = NavEnv::new(spec).context("building the env")?;
    let ctx = env.context().clone();
    let planner = ctx.grid_planner(env.spec())?;
    let mut rng = ChaCha8Rng::seed_from_u64(args.seed ^ 0x5eed);
    let bar = if args.json {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(u64::from(args.episodes))
    };
    bar.set_style(ProgressStyle::with_template(
        "{bar:40} {pos}/{len} episodes {msg}",
    )?);
    let (mut successes, mut spl_sum, mut steps, mut collision_steps) = (0u32, 0.0f64, 0u64, 0u64);
    for i in 0..args.episodes {
        env.reset(Some(args.seed + u64::from(i)), &ResetOptions::default())?;
        loop {
            let info = env.info().context("no info")?.clone();
            let action = match args.policy {
                Policy::Expert => {
                    let path = env.plan(&planner)?;
                    let pose = env.pose().context("no pose")?;
                    expert_action(
                        mode,
                        &motion,
                        pose,
                        &path,
                        info.distance_to_goal_m <= success_m,
                    )
                }
                Policy::Random => match mode {
                    ActionMode::Discrete => {
                        Action::Discrete(DiscreteAction::from_index(rng.random_range(1..4))?)
                    }
                    ActionMode::Continuous => Action::Velocity {
                        linear_mps: rng.random_range(-1.0..=1.0) * motion.max_linear_mps,
                        angular_radps: rng.random_range(-1.0..=1.0) * motion.max_angular_radps,
                        stop: false,
                    },
                },
            };
            let s = env.step(&action)?;
            if s.terminated || s.truncated {
                steps += u64::from(s.info.episode_step);
                collision_steps += u64::from(s.info.collisions);
                if s.info.success {
                    successes += 1;
                    let l = f64::from(s.info.start_geodesic_m);
                    let p = f64::from(s.info.path_length_m);
                    spl_sum += if p.max(l) > 0.0 { l / p.max(l) } else { 1.0 };
                }
                break;
            }
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    let n = f64::from(args.episodes.max(1));
    let report = serde_json::json!({
        "env": env.spec().id,
        "policy": format!("{:?}", args.policy).to_lowercase(),
        "episodes": args.episodes,
        "success": f64::from(successes) / n,
        "spl": spl_sum / n,
        "collision_rate": if steps > 0 { collision_steps as f64 / steps as f64 } else { 0.0 },
        "mean_steps": steps as f64 / n,
        "planner": "grid over the exact scene field (until the USA-Net map lands)",
    });
    println!("{}", serde_json::to_string_pretty(&report)?);
    Ok(())
}
