//! The `usanet` command-line tool.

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
enum Command {}

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match cli.command {}
}
