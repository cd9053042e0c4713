//! The `usanet` command-line tool.

mod sensor_cmd;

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
    /// Performance benchmarks, printed as JSON.
    #[command(subcommand)]
    Bench(sensor_cmd::BenchCommand),
    /// The SDF bias of noisy point clouds: curve (CSV + PNG) and estimator.
    Bias(sensor_cmd::BiasArgs),
}

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Bench(cmd) => sensor_cmd::run_bench(cmd),
        Command::Bias(args) => sensor_cmd::run_bias(args),
    }
}
