//! The `usanet` command-line tool.

use clap::{Parser, Subcommand};

mod scene_generate_cmd;

/// usanet: scenes, sensors, USA-Net maps, planners and a gym environment for language-goal
/// robot navigation.
#[derive(Parser)]
#[command(name = "usanet", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Generate a procedural Habitat scene dataset (temporary top-level wiring; the lead moves
    /// it under `usanet scene generate`).
    SceneGenerate(scene_generate_cmd::GenerateArgs),
}

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::SceneGenerate(args) => scene_generate_cmd::run(args),
    }
}
