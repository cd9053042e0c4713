//! `usanet scene ...`: inspect and generate scenes.

use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, Subcommand};
use serde::Serialize;
use usanet::scene::{Scene, load_scene};

/// Scene commands.
#[derive(Subcommand)]
pub enum SceneCommand {
    /// Print the objects, bounds and floor height of a scene (any supported format).
    Info(InfoArgs),
    /// Generate a procedural ReplicaCAD-like Habitat scene dataset.
    Generate(crate::scene_generate_cmd::GenerateArgs),
    /// Dataset statistics of a house split (rooms, floor area, objects, categories, colours):
    /// a Markdown table and histogram PNGs.
    Stats(crate::houses_cmd::StatsArgs),
}

/// Arguments of `usanet scene info`.
#[derive(Args)]
pub struct InfoArgs {
    /// A .glb/.gltf file, a *.scene_instance.json, or a *.scene_dataset_config.json (with --name).
    pub path: PathBuf,
    /// Scene name inside a dataset config.
    #[arg(long)]
    pub name: Option<String>,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Runs a scene command.
pub fn run(command: SceneCommand) -> anyhow::Result<()> {
    match command {
        SceneCommand::Info(args) => info(args),
        SceneCommand::Generate(args) => crate::scene_generate_cmd::run(args),
        SceneCommand::Stats(args) => crate::houses_cmd::stats(args),
    }
}

#[derive(Serialize)]
struct ObjectInfo {
    name: String,
    label: String,
    description: Option<String>,
    instance_id: u32,
    triangles: usize,
    bbox_min: [f32; 3],
    bbox_max: [f32; 3],
}

#[derive(Serialize)]
struct SceneInfo {
    source: String,
    objects: Vec<ObjectInfo>,
    triangles: usize,
    bbox_min: [f32; 3],
    bbox_max: [f32; 3],
    floor_z: Option<f32>,
    /// Floor area by height within 2 cm (the robot's ground clearance).
    floor: Option<usanet::scene::FloorProfile>,
}

fn describe(scene: &Scene, source: String) -> SceneInfo {
    let (lo, hi) = scene.bounds().unwrap_or_default();
    SceneInfo {
        source,
        objects: scene
            .objects
            .iter()
            .map(|o| {
                let (a, b) = o.bounds().unwrap_or_default();
                ObjectInfo {
                    name: o.name.clone(),
                    label: o.label.clone(),
                    description: o.description.clone(),
                    instance_id: o.instance_id,
                    triangles: o.triangle_count(),
                    bbox_min: a.to_array(),
                    bbox_max: b.to_array(),
                }
            })
            .collect(),
        triangles: scene.triangle_count(),
        bbox_min: lo.to_array(),
        bbox_max: hi.to_array(),
        floor_z: scene.floor_z(),
        floor: scene.floor_profile(0.02),
    }
}

fn info(args: InfoArgs) -> anyhow::Result<()> {
    let scene = load_scene(&args.path, args.name.as_deref())
        .with_context(|| format!("loading scene {}", args.path.display()))?;
    let info = describe(&scene, args.path.display().to_string());
    if args.json {
        println!("{}", serde_json::to_string_pretty(&info)?);
        return Ok(());
    }
    println!("{}", info.source);
    println!(
        "{:>4}  {:<36} {:<22} {:>9}  {:<26} {:<26}",
        "id", "name", "label", "triangles", "bbox min (m)", "bbox max (m)"
    );
    let fmt = |v: [f32; 3]| format!("{:7.3} {:7.3} {:7.3}", v[0], v[1], v[2]);
    for o in &info.objects {
        println!(
            "{:>4}  {:<36} {:<22} {:>9}  {:<26} {:<26}",
            o.instance_id,
            o.name,
            o.label,
            o.triangles,
            fmt(o.bbox_min),
            fmt(o.bbox_max)
        );
    }
    println!(
        "{} objects, {} triangles, bounds {} .. {}, floor z {}",
        info.objects.len(),
        info.triangles,
        fmt(info.bbox_min),
        fmt(info.bbox_max),
        info.floor_z
            .map_or("unknown".into(), |z| format!("{z:.3} m"))
    );
    if let Some(f) = info.floor {
        println!(
            "floor: {:.1} m² within {:.0} cm of its height, {:.1} m² up to {:.0} cm above it \
             (highest {:.3} m), {:.1} m² below it: {:.1} % off the floor height",
            f.flat_m2,
            f.tolerance_m * 100.0,
            f.raised_m2,
            usanet::scene::FloorProfile::BAND_M * 100.0,
            f.max_rise_m,
            f.sunk_m2,
            f.uneven_share() * 100.0
        );
    }
    Ok(())
}
