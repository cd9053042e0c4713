//! The `usanet` command-line tool.

mod bench_mapping_cmd;
mod capture_cmd;
mod demo_cmd;
mod demos_cmd;
mod embed_cmd;
mod episodes_cmd;
mod eval_cmd;
mod goal_cmd;
mod houses_cmd;
mod import_cmd;
mod map_cmd;
mod plan_cmd;
mod progress;
mod rollout_cmd;
mod scene_cmd;
mod scene_generate_cmd;
mod sensor_cmd;
mod spec_args;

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
    /// Scan a scene and write an RGB-D + semantic dataset.
    Capture(capture_cmd::CaptureArgs),
    /// Import a real scan (Record3D, TUM RGB-D, iSDF / Replica) as a dataset.
    #[command(subcommand)]
    Import(import_cmd::ImportCommand),
    /// Write a dataset as a Record3D, TUM RGB-D or iSDF scan.
    Export(import_cmd::ExportArgs),
    /// Performance benchmarks, printed as JSON.
    #[command(subcommand)]
    Bench(sensor_cmd::BenchCommand),
    /// Fixed episode sets (Habitat's format).
    #[command(subcommand)]
    Episodes(episodes_cmd::EpisodesCommand),
    /// Run a policy in an environment: success, SPL, collision rate (JSON).
    Rollout(rollout_cmd::RolloutArgs),
    /// Record expert demonstrations (episodes, actions, poses; observations on request).
    Demos(demos_cmd::DemosArgs),
    /// The SDF bias of noisy point clouds: curve (CSV + PNG) and estimator.
    Bias(sensor_cmd::BiasArgs),
    /// Embed texts with the text encoder, or rank labels against a query.
    Embed(embed_cmd::EmbedArgs),
    /// Manage model files (`usanet models fetch`).
    Models(embed_cmd::ModelsArgs),
    /// Train a USA-Net map from a simulated scan of a scene.
    Train(map_cmd::TrainArgs),
    /// Evaluate and benchmark USA-Net maps.
    #[command(subcommand)]
    Map(map_cmd::MapCommand),
    /// What goal texts mean in a scene (the resolver of the env, eval and planners), or how
    /// many queries of a file resolve to their labels.
    Goal(goal_cmd::GoalArgs),
    /// Plan a path on a trained map (baseline, grid or gradient planner).
    Plan(plan_cmd::PlanArgs),
    /// Evaluate every planner on a scene and its map: Tables I and II, collisions, SPL.
    Eval(eval_cmd::EvalArgs),
    /// One command from a scene to a report: capture, map, evaluation, planners, rollout.
    Demo(demo_cmd::DemoArgs),
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Scene(c) => scene_cmd::run(c),
        Command::Capture(args) => capture_cmd::run(args),
        Command::Import(cmd) => import_cmd::run_import(cmd),
        Command::Export(args) => import_cmd::run_export(args),
        Command::Bench(cmd) => sensor_cmd::run_bench(cmd),
        Command::Bias(args) => sensor_cmd::run_bias(args),
        Command::Embed(args) => embed_cmd::run_embed(args),
        Command::Models(args) => embed_cmd::run_models(args),
        Command::Demos(args) => demos_cmd::run(args),
        Command::Train(args) => map_cmd::run_train(args),
        Command::Map(cmd) => map_cmd::run_map(cmd),
        Command::Goal(args) => goal_cmd::run(args),
        Command::Plan(args) => plan_cmd::run(args),
        Command::Eval(args) => eval_cmd::run(args),
        Command::Rollout(args) => rollout_cmd::run(args),
        Command::Episodes(cmd) => episodes_cmd::run(cmd),
        Command::Demo(args) => demo_cmd::run(args),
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
