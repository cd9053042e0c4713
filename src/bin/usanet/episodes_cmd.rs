//! `usanet episodes generate`: a fixed episode set in Habitat's format (through
//! [`usanet::env::EpisodeSet::generate`], or [`usanet::env::EpisodeSet::generate_for_goals`]
//! for given goal texts and instance and room goals).

use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, Subcommand};
use usanet::env::{EpisodeSet, NavEnv};

use crate::spec_args::SpecArgs;

/// `usanet episodes ...`.
#[derive(Subcommand, Debug)]
pub enum EpisodesCommand {
    /// Draw episodes with the env's reset sampling and write them (gzipped JSON, Habitat's
    /// ObjectNav format; episode i is what `reset(seed + i)` starts).
    Generate(GenerateArgs),
    /// Fixed episode sets of a house split (`LangNavHouses-v0`): easy / medium / hard
    /// geodesic bins, one file per goal split (`seen`, `synonyms`, `unseen`).
    Houses(crate::houses_cmd::EpisodesHousesArgs),
}

/// Arguments of `usanet episodes generate`.
#[derive(Args, Debug)]
pub struct GenerateArgs {
    /// Env id (`LangNav-v0` or `usanet/LangNav-v0`, found in $USANET_ENVS_DIR then the shipped
    /// specs) or a spec file (`.toml`).
    #[arg(long)]
    env: String,
    /// Number of episodes.
    #[arg(long, default_value_t = 100)]
    count: usize,
    /// Seed of episode 0 (episode i uses seed + i, as `usanet rollout --seed`).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output file (`*.json.gz`), written atomically.
    #[arg(long)]
    out: PathBuf,
    /// A goal text (repeatable; episode i asks for the (i mod n)-th): any text `reset`
    /// takes, "go to the fridge", "the lamp next to the bed", "go to the kitchen". Instance
    /// and room goals are written with `goal_object_id` / `goal_room`, so a replay scores that
    /// object or that room. Resolved with the spec's text encoder.
    #[arg(long = "goal")]
    goals: Vec<String>,
    /// Also draw instance and room goals from the scene's ground truth ("the lamp next to
    /// the bed" where one lamp is clearly beside a bed, "the plant in the bedroom", "go to the
    /// kitchen"; the goals `usanet eval --instance-and-room-goals` measures), seeded by
    /// --seed.
    #[arg(long)]
    instance_and_room_goals: bool,
    // --envs-dir, --scene, --scene-name.
    #[command(flatten)]
    spec: SpecArgs,
}

/// Runs an `episodes` command.
pub fn run(cmd: EpisodesCommand) -> anyhow::Result<()> {
    match cmd {
        EpisodesCommand::Generate(args) => generate(args),
        EpisodesCommand::Houses(args) => crate::houses_cmd::episodes(args),
    }
}

fn generate(args: GenerateArgs) -> anyhow::Result<()> {
    let mut spec = args.spec.find(&args.env)?;
    // Episodes are drawn, not replayed.
    spec.task.episodes_file = None;
    let with_goals = !args.goals.is_empty() || args.instance_and_room_goals;
    if !with_goals {
        // Episodes hold goal texts, not embeddings: the weight-free encoder draws the same
        // set without loading (or fetching) MiniLM.
        spec.encoder = usanet::embed::EncoderConfig::Hashed(Default::default());
    }
    let mut env = NavEnv::new(spec).context("building the env")?;
    let set = if with_goals {
        let mut goals = args.goals.clone();
        if args.instance_and_room_goals {
            let drawn = usanet::eval::instance_and_room_queries(
                env.context().scene(),
                args.seed,
                usanet::eval::StructuredQueryCounts::default(),
            );
            anyhow::ensure!(
                !drawn.is_empty() || !goals.is_empty(),
                "the scene gives no instance or room goal (no label with two objects apart, \
                 no rooms)"
            );
            goals.extend(drawn.into_iter().map(|q| q.text));
        }
        EpisodeSet::generate_for_goals(&mut env, &goals, args.count, args.seed)?
    } else {
        EpisodeSet::generate(&mut env, args.count, args.seed)?
    };
    set.write(&args.out)?;
    eprintln!(
        "wrote {} episodes ({} goal categories) to {}",
        set.len(),
        set.goals_by_category.len(),
        args.out.display()
    );
    Ok(())
}
