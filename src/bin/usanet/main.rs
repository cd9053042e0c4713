//! The `usanet` command-line tool.

mod embed_cmd;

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
    /// Embed texts with the text encoder, or rank labels against a query.
    Embed(embed_cmd::EmbedArgs),
    /// Manage model files (`usanet models fetch`).
    Models(embed_cmd::ModelsArgs),
}

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Embed(args) => embed_cmd::run_embed(args),
        Command::Models(args) => embed_cmd::run_models(args),
    }
}
