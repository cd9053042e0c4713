//! `usanet capture`: scan a scene and write an RGB-D + semantic dataset.

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::Context;
use clap::Args;
use usanet::physics::{PhysicsScene, RobotConfig};
use usanet::progress::Progress;
use usanet::scene::load_scene;
use usanet::sensor::{CaptureConfig, Manifest, NoiseConfig, capture, write_dataset};

use crate::progress::Bars;

/// Arguments of `usanet capture`.
#[derive(Args)]
pub struct CaptureArgs {
    /// The scene (any supported format).
    pub scene: PathBuf,
    /// Output dataset folder (written atomically).
    #[arg(long)]
    pub out: PathBuf,
    /// Scene name inside a dataset config.
    #[arg(long)]
    pub name: Option<String>,
    /// Downward frames of the scan (the look-up frames come on top).
    #[arg(long, default_value_t = 240)]
    pub frames: usize,
    /// Every this many poses the head also looks up at +30 degrees (ceiling, tops of walls);
    /// 0 = never.
    #[arg(long, default_value_t = 3)]
    pub look_up_every: usize,
    /// Noise preset: none, realsense, realsense_bad_pose.
    #[arg(long, default_value = "realsense")]
    pub noise: String,
    /// Image width in pixels.
    #[arg(long, default_value_t = 160)]
    pub width: u32,
    /// Image height in pixels.
    #[arg(long, default_value_t = 120)]
    pub height: u32,
    /// Seed of the scan headings and of the noise.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Replace an existing dataset at --out.
    #[arg(long)]
    pub force: bool,
}

/// Runs `usanet capture`.
pub fn run(args: CaptureArgs) -> anyhow::Result<()> {
    let scene = load_scene(&args.scene, args.name.as_deref())
        .with_context(|| format!("loading scene {}", args.scene.display()))?;
    let physics = PhysicsScene::new(&scene, RobotConfig::default())?;
    let mut config = CaptureConfig {
        frames: args.frames,
        look_up_every: args.look_up_every,
        width: args.width,
        height: args.height,
        noise: NoiseConfig::preset(&args.noise)?.with_seed(args.seed),
        ..CaptureConfig::default()
    };
    config.scan.seed = args.seed;
    let scene = Arc::new(scene);
    let bars = Bars::new();
    bars.begin("render", Some(config.total_frames() as u64));
    let frames = capture(scene.clone(), &physics, &config, &bars)?;
    bars.end();
    // The noise seed is `args.seed` (`with_seed` above): the manifest's capture seed.
    let manifest = Manifest::for_capture(
        args.scene.display().to_string(),
        args.name.clone(),
        &scene,
        &config,
        frames.len(),
    );
    bars.begin("write", Some(frames.len() as u64));
    write_dataset(&args.out, &manifest, &frames, args.force, &bars)?;
    bars.end();
    eprintln!("wrote {} frames to {}", frames.len(), args.out.display());
    Ok(())
}
