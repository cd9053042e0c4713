//! The `usanet` command-line tool.

mod scene_cmd;
mod scene_generate_cmd;

use clap::{Parser, Subcommand};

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
    /// Inspect and generate scenes.
    #[command(subcommand)]
    Scene(scene_cmd::SceneCommand),
    /// Generate a procedural Habitat scene dataset (temporary top-level wiring until it moves
    /// under `usanet scene generate`).
    SceneGenerate(scene_generate_cmd::GenerateArgs),
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Scene(c) => scene_cmd::run(c),
        Command::SceneGenerate(args) => scene_generate_cmd::run(args),
    }
}

fn main() -> std::process::ExitCode {
    match run(Cli::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
