//! The `usanet` command-line tool.

mod scene_cmd;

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
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Scene(c) => scene_cmd::run(c),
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
