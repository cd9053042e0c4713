//! `usanet train` and `usanet map ...`: train a USA-Net map, evaluate it against the scene.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use anyhow::Context;
use clap::{Args, Subcommand, ValueEnum};
use usanet::embed::{EncoderConfig, EncoderFallback, HashedConfig, MiniLmConfig, resolve_encoder};
use usanet::eval::{MapEvalConfig, evaluate_map_with_uncorrected, write_heat_png};
use usanet::map::{
    FrameEvalConfig, HELD_OUT_FILE, InMemoryData, MapConfig, MapDevice, MapRecipe, ScanSubject,
    TrainRunOptions, TrainedMap, Trainer, TrainingSource, evaluate_on_frames,
};
use usanet::math::{Vec2, Vec3};
use usanet::scene::{GroundTruth, load_scene};
use usanet::sensor::{CaptureConfig, DATASET_MANIFEST, DatasetReader, NoiseConfig};
use usanet::store::{ArtefactKey, ArtefactStore};

/// Which text encoder embeds the object labels.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum Encoder {
    /// all-MiniLM-L6-v2 (needs `usanet models fetch`).
    Minilm,
    /// all-mpnet-base-v2 (needs `usanet models fetch --model mpnet`; 6-7 times MiniLM's compute).
    Mpnet,
    /// Hashed character n-grams (no model files; a fallback for tests).
    Hashed,
}

fn encoder_config(kind: Encoder) -> EncoderConfig {
    match kind {
        Encoder::Minilm => EncoderConfig::MiniLm(MiniLmConfig::default()),
        Encoder::Mpnet => EncoderConfig::Mpnet(usanet::embed::MpnetConfig::default()),
        Encoder::Hashed => EncoderConfig::Hashed(HashedConfig::default()),
    }
}

/// The encoder of that kind ([`usanet::embed::resolve_encoder`]: one instance per process).
pub fn encoder(kind: Encoder) -> anyhow::Result<Box<dyn usanet::embed::Embedder>> {
    let resolved = resolve_encoder(&encoder_config(kind), EncoderFallback::Fail, &mut |n| {
        eprintln!("{n}")
    })
    .context("loading the text encoder")?;
    Ok(Box::new(resolved.embedder))
}

/// Training device.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum DeviceArg {
    /// burn flex CPU backend.
    Cpu,
    /// burn wgpu backend (feature `gpu`).
    Gpu,
}

impl From<DeviceArg> for MapDevice {
    fn from(d: DeviceArg) -> Self {
        match d {
            DeviceArg::Cpu => MapDevice::Cpu,
            DeviceArg::Gpu => MapDevice::Gpu,
        }
    }
}

/// Capture options shared by `train` and `map bench`.
#[derive(Args, Debug, Clone)]
pub struct CaptureArgs {
    /// Noise preset of the simulated capture: none, realsense, realsense_bad_pose.
    #[arg(long, default_value = "realsense")]
    noise: String,
    /// Downward frames of the scan (the look-up frames come on top).
    #[arg(long, default_value_t = 240)]
    frames: usize,
    /// Render resolution, WIDTHxHEIGHT.
    #[arg(long, default_value = "160x120")]
    resolution: String,
    /// Camera pitch, degrees (negative looks down).
    #[arg(long, default_value_t = -20.0)]
    pitch_deg: f32,
    /// Every this many poses the head also looks up at +30 degrees (ceiling, tops of walls);
    /// 0 = never.
    #[arg(long, default_value_t = 3)]
    look_up_every: usize,
    /// Scene name inside a multi-scene dataset config.
    #[arg(long)]
    name: Option<String>,
    /// Text encoder.
    #[arg(long, value_enum, default_value = "minilm")]
    encoder: Encoder,
}

/// The scan the capture options describe.
fn capture_config(args: &CaptureArgs) -> anyhow::Result<CaptureConfig> {
    let (w, h) = args
        .resolution
        .split_once('x')
        .and_then(|(w, h)| Some((w.parse::<u32>().ok()?, h.parse::<u32>().ok()?)))
        .with_context(|| {
            format!(
                "--resolution: expected WIDTHxHEIGHT, found {:?}",
                args.resolution
            )
        })?;
    Ok(CaptureConfig {
        frames: args.frames,
        width: w,
        height: h,
        pitch_deg: args.pitch_deg,
        look_up_every: args.look_up_every,
        noise: NoiseConfig::preset(&args.noise)?,
        ..CaptureConfig::default()
    })
}

/// The recipe of the capture options (the default map config).
fn capture_recipe(args: &CaptureArgs) -> anyhow::Result<MapRecipe> {
    Ok(MapRecipe {
        capture: capture_config(args)?,
        encoder: encoder_config(args.encoder),
        ..MapRecipe::default()
    })
}

/// Calls `f` with what `path` is to train from: a dataset folder, or the scene there (loaded
/// with the capture options' scene name).
fn with_training_source<T>(
    path: &Path,
    args: &CaptureArgs,
    f: impl FnOnce(TrainingSource<'_>) -> anyhow::Result<T>,
) -> anyhow::Result<T> {
    if let Some(dataset) = TrainingSource::dataset(path) {
        return f(dataset);
    }
    let scene = Arc::new(
        load_scene(path, args.name.as_deref())
            .with_context(|| format!("loading scene {}", path.display()))?,
    );
    let source = path.display().to_string();
    f(TrainingSource::Scene(ScanSubject {
        scene: &scene,
        source: &source,
        name: args.name.as_deref(),
    }))
}

/// The frames of a dataset folder, or the capture options' scan of a scene (in `store`:
/// reused when stored) with its key.
fn training_data(
    path: &Path,
    args: &CaptureArgs,
    store: &ArtefactStore,
) -> anyhow::Result<(InMemoryData, Option<ArtefactKey>)> {
    let recipe = capture_recipe(args)?;
    with_training_source(path, args, |source| {
        Ok(recipe.training_data(source, store, &crate::progress::Bars::new())?)
    })
}

/// `usanet train SCENE --out MAP`.
#[derive(Args, Debug)]
pub struct TrainArgs {
    /// What to train from: a dataset folder written by `usanet capture` (its frames are used
    /// as they are; the capture options are ignored), or a scene (glTF/GLB, Habitat dataset
    /// config or scene instance) to scan first with the capture options.
    scene: PathBuf,
    /// Output map folder (checkpoints are written here; resumed when it exists).
    #[arg(long)]
    out: PathBuf,
    /// Total training steps (overrides the config).
    #[arg(long)]
    steps: Option<usize>,
    /// Map config JSON (defaults otherwise).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Stop after this many seconds of training (wall time; the checkpoint is written).
    #[arg(long)]
    time_limit_s: Option<f64>,
    /// Start from scratch even if `--out` holds a checkpoint.
    #[arg(long)]
    fresh: bool,
    /// Dataset only: leave every K-th frame (K-1, 2K-1, ...) out of training and record them
    /// in the map folder (`held_out.json`) for `usanet map eval` without a mesh.
    #[arg(long)]
    hold_out_every: Option<usize>,
    /// Where to train: cpu (burn flex) or gpu (burn wgpu; needs a build with `--features gpu`).
    #[arg(long, value_enum, default_value = "cpu")]
    device: DeviceArg,
    /// The artefact store scans (and finished CPU maps of a scene) are kept in, shared with
    /// the env's map expert and the demo [default: ~/.cache/usanet/store].
    #[arg(long)]
    cache: Option<PathBuf>,
    #[command(flatten)]
    capture: CaptureArgs,
}

fn store_at(dir: Option<&Path>) -> anyhow::Result<ArtefactStore> {
    Ok(ArtefactStore::at(match dir {
        Some(d) => d.to_path_buf(),
        None => ArtefactStore::default_root()
            .context("no cache folder: set $HOME or $XDG_CACHE_HOME, or pass --cache DIR")?,
    }))
}

/// Runs `usanet train`: [`MapRecipe::train_run`] with the arguments.
pub fn run_train(args: TrainArgs) -> anyhow::Result<()> {
    let mut map = match &args.config {
        Some(p) => MapConfig::from_file(p)?,
        None => MapConfig::default(),
    };
    if let Some(s) = args.steps {
        map.steps = s;
    }
    let recipe = MapRecipe {
        capture: capture_config(&args.capture)?,
        map,
        encoder: encoder_config(args.capture.encoder),
    };
    let options = TrainRunOptions {
        resume: !args.fresh,
        time_limit_s: args.time_limit_s,
        device: args.device.into(),
        hold_out_every: args.hold_out_every,
    };
    let store = store_at(args.cache.as_deref())?;
    let progress = crate::progress::Bars::new();
    let report = with_training_source(&args.scene, &args.capture, |source| {
        Ok(recipe.train_run(source, &args.out, &store, &options, &progress)?)
    })?;
    println!(
        "{}",
        serde_json::json!({
            "out": report.out.display().to_string(),
            "stored": report.stored.as_ref().map(|d| d.display().to_string()),
            "steps": report.steps,
            "seconds": report.seconds,
            "steps_per_s": report.steps_per_s(),
            "final_loss": report.final_loss,
        })
    );
    Ok(())
}

/// `usanet map ...`.
#[derive(Subcommand, Debug)]
pub enum MapCommand {
    /// Measure a trained map against the exact scene.
    Eval(EvalArgs),
    /// Time training steps (JSON): the given network on a capture of the scene.
    Bench(BenchArgs),
    /// Rebuild a map's observed space (`observed.json`: free space, obstacle points, floor
    /// heights) from its scan, as the current version computes it; the network is kept.
    Observe(ObserveArgs),
}

/// `usanet map observe MAP SCENE`.
#[derive(Args, Debug)]
pub struct ObserveArgs {
    /// Map folder written by `usanet train`.
    map: PathBuf,
    /// The scene or dataset the map was trained on (with the capture options it was trained
    /// with: the scan is read from the cache when stored).
    scene: PathBuf,
    /// Artefact store (default: `$USANET_CACHE` or `~/.cache/usanet/store`).
    #[arg(long)]
    cache: Option<PathBuf>,
    #[command(flatten)]
    capture: CaptureArgs,
}

/// `usanet map eval MAP --scene SCENE`.
#[derive(Args, Debug)]
pub struct EvalArgs {
    /// Map folder written by `usanet train`.
    map: PathBuf,
    /// The scene the map was trained on. Without it (a real scan has no mesh) the map is
    /// measured against held-out frames of its dataset instead: depth reprojection error and
    /// coverage.
    #[arg(long)]
    scene: Option<PathBuf>,
    /// Without --scene: the dataset whose frames to compare (default: the map's training
    /// source).
    #[arg(long)]
    dataset: Option<PathBuf>,
    /// Scene name inside a multi-scene dataset config.
    #[arg(long)]
    name: Option<String>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
    /// Write PNG pictures (SDF slice, similarity heat map) into this folder.
    #[arg(long)]
    pictures: Option<PathBuf>,
    /// A map trained on the same data with `"bias_correction": {"type": "off"}`: gives
    /// `nav_iou_uncorrected` (null without it).
    #[arg(long)]
    uncorrected: Option<PathBuf>,
    /// Query for the similarity heat map.
    #[arg(long, default_value = "sofa")]
    query: String,
    /// Text encoder (the one used for training).
    #[arg(long, value_enum, default_value = "minilm")]
    encoder: Encoder,
}

/// `usanet map bench SCENE`.
#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Scene to capture.
    scene: PathBuf,
    /// Timed steps.
    #[arg(long, default_value_t = 30)]
    steps: usize,
    /// Untimed warm-up steps.
    #[arg(long, default_value_t = 3)]
    warmup: usize,
    /// Map config JSON.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Where to train.
    #[arg(long, value_enum, default_value = "cpu")]
    device: DeviceArg,
    #[command(flatten)]
    capture: CaptureArgs,
}

/// Runs `usanet map ...`.
pub fn run_map(cmd: MapCommand) -> anyhow::Result<()> {
    match cmd {
        MapCommand::Eval(a) => run_eval(a),
        MapCommand::Bench(a) => run_bench(a),
        MapCommand::Observe(a) => run_observe(a),
    }
}

/// `usanet map observe`: the observed space of `args.map`'s config, rebuilt from the scan and
/// written atomically (a temporary file renamed over `observed.json`).
fn run_observe(args: ObserveArgs) -> anyhow::Result<()> {
    let meta = args.map.join("map.json");
    let text = std::fs::read_to_string(&meta)
        .with_context(|| format!("reading {} (is it a map folder?)", meta.display()))?;
    let value: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{}: not JSON", meta.display()))?;
    let config: usanet::map::ObservedSpaceConfig = match value.pointer("/config/observed") {
        Some(v) => serde_json::from_value(v.clone())
            .with_context(|| format!("{}: `config.observed`", meta.display()))?,
        None => usanet::map::ObservedSpaceConfig::default(),
    };
    let store = store_at(args.cache.as_deref())?;
    let (data, _) = training_data(&args.scene, &args.capture, &store)?;
    let t = Instant::now();
    let space = usanet::map::ObservedSpace::from_data(&data, config)?;
    let tmp = tempfile::tempdir_in(&args.map)
        .with_context(|| format!("a temporary folder in {}", args.map.display()))?;
    space.write(tmp.path())?;
    let file = usanet::map::OBSERVED_FILE;
    std::fs::rename(tmp.path().join(file), args.map.join(file))
        .with_context(|| format!("replacing {}", args.map.join(file).display()))?;
    eprintln!(
        "rebuilt {} from {} frames in {:.1} s",
        args.map.join(file).display(),
        data.frames.len(),
        t.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Cell size of the slice pictures, metres.
const SLICE_CELL_M: f32 = 0.05;

/// Writes `dir/sdf_slice.png`: the map's SDF on the horizontal slice at
/// height `z` over `lo..hi`, -0.2 to 1.5 m. Returns the slice's cell centres (row by row from
/// `lo`) and its width and height in cells, for more pictures of the same slice.
fn write_sdf_slice(
    map: &TrainedMap,
    dir: &Path,
    lo: Vec2,
    hi: Vec2,
    z: f32,
) -> anyhow::Result<(Vec<Vec3>, u32, u32)> {
    let cell = SLICE_CELL_M;
    let (w, h) = (
        ((hi.x - lo.x) / cell).ceil() as u32,
        ((hi.y - lo.y) / cell).ceil() as u32,
    );
    let pts: Vec<Vec3> = (0..h)
        .flat_map(|j| {
            (0..w).map(move |i| {
                Vec3::new(
                    lo.x + (i as f32 + 0.5) * cell,
                    lo.y + (j as f32 + 0.5) * cell,
                    z,
                )
            })
        })
        .collect();
    write_heat_png(
        &dir.join("sdf_slice.png"),
        &map.try_sdf(&pts)?,
        w,
        h,
        -0.2,
        1.5,
    )?;
    Ok((pts, w, h))
}

fn run_eval_without_mesh(args: &EvalArgs) -> anyhow::Result<()> {
    let map = TrainedMap::load(&args.map, encoder(args.encoder)?)?;
    let dataset = args
        .dataset
        .clone()
        .unwrap_or_else(|| PathBuf::from(&map.meta().source));
    if !dataset.join(DATASET_MANIFEST).is_file() {
        anyhow::bail!(
            "{}: no scene given and the map's source {} is no dataset: pass --scene SCENE or \
             --dataset DIR",
            args.map.display(),
            dataset.display()
        );
    }
    let reader = DatasetReader::open(&dataset)?;
    let held_out: Option<Vec<usize>> = match std::fs::read(args.map.join(HELD_OUT_FILE)) {
        Ok(bytes) => Some(
            serde_json::from_slice::<serde_json::Value>(&bytes)?["frames"]
                .as_array()
                .map(|a| {
                    a.iter()
                        .filter_map(|v| v.as_u64())
                        .map(|v| v as usize)
                        .collect()
                })
                .unwrap_or_default(),
        ),
        Err(_) => None,
    };
    let (frames_idx, which) = match held_out {
        Some(f) if !f.is_empty() => (f, "held-out frames"),
        _ => (
            (0..reader.len()).collect(),
            "training frames (train with --hold-out-every K to hold some out)",
        ),
    };
    let frames = frames_idx
        .iter()
        .map(|&i| reader.frame(i))
        .collect::<Result<Vec<_>, _>>()?;
    let report = evaluate_on_frames(
        &map,
        &frames,
        &reader.manifest.intrinsics,
        &FrameEvalConfig::default(),
    )?;
    if let (Some(dir), Some(o)) = (&args.pictures, map.observed()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let (lo, hi) = o.bounds();
        write_sdf_slice(&map, dir, lo, hi, o.floor_z + 0.5)?;
    }
    if args.json {
        let mut v = serde_json::to_value(&report)?;
        v["compared"] = serde_json::json!(which);
        v["dataset"] = serde_json::json!(dataset.display().to_string());
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!(
            "no mesh: the map against {} {} of {}",
            report.frames,
            which,
            dataset.display()
        );
        println!("depth MAE                 {:.4} m", report.depth_mae_m);
        println!("depth median error        {:.4} m", report.depth_median_m);
        println!(
            "depth agreement           {:.3} (within 5 cm + 5 %)",
            report.depth_agreement
        );
        println!("rays missing the surface  {:.3}", report.missed);
        match report.observed_area_m2 {
            Some(a) => println!("observed floor area       {a:.1} m^2"),
            None => println!("observed floor area       n/a (the map keeps no observed space)"),
        }
    }
    Ok(())
}

fn run_eval(args: EvalArgs) -> anyhow::Result<()> {
    let Some(scene_path) = args.scene.clone() else {
        return run_eval_without_mesh(&args);
    };
    let scene = load_scene(&scene_path, args.name.as_deref())
        .with_context(|| format!("loading scene {}", scene_path.display()))?;
    let map = TrainedMap::load(&args.map, encoder(args.encoder)?)?;
    let raw = match &args.uncorrected {
        Some(p) => Some(TrainedMap::load(p, encoder(args.encoder)?)?),
        None => None,
    };
    let report =
        evaluate_map_with_uncorrected(&map, raw.as_ref(), &scene, &MapEvalConfig::default())?;
    if let Some(dir) = &args.pictures {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let truth = GroundTruth::new(&scene)?;
        let (lo, hi) = truth.bounds();
        let (pts, w, h) = write_sdf_slice(
            &map,
            dir,
            lo.truncate(),
            hi.truncate(),
            truth.floor_z() + 0.5,
        )?;
        let sim = map.try_similarity(&pts, &args.query)?;
        let (mn, mx) = sim
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        write_heat_png(&dir.join("similarity.png"), &sim, w, h, mn, mx)?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!("sdf MAE (within 2 m)      {:.4} m", report.sdf_mae_m);
        println!("sdf MAE (within 0.3 m)    {:.4} m", report.sdf_mae_near_m);
        println!("navigable IoU             {:.3}", report.nav_iou);
        if let Some(v) = report.nav_iou_planner {
            println!("navigable IoU (planner)   {v:.3}");
        }
        match report.nav_iou_uncorrected {
            Some(v) => println!("navigable IoU (no corr.)  {v:.3}"),
            None => println!("navigable IoU (no corr.)  n/a (pass --uncorrected MAP_OFF)"),
        }
        println!("semantic top-1            {:.3}", report.semantic_top1);
        println!("label hit rate            {:.3}", report.label_hit_rate);
    }
    Ok(())
}

fn run_bench(args: BenchArgs) -> anyhow::Result<()> {
    let config = match &args.config {
        Some(p) => MapConfig::from_file(p)?,
        None => MapConfig::default(),
    };
    let (data, _) = training_data(&args.scene, &args.capture, &store_at(None)?)?;
    let enc = encoder(args.capture.encoder)?;
    let mut trainer = Trainer::new_on(config.clone(), &data, enc.as_ref(), args.device.into())?;
    for _ in 0..args.warmup {
        trainer.step(&data)?;
    }
    trainer.reset_timings();
    let mut times = Vec::with_capacity(args.steps);
    for _ in 0..args.steps {
        let t = Instant::now();
        trainer.step(&data)?;
        times.push(t.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    let split = {
        let t = trainer.timings();
        let k = t.steps.max(1) as f64;
        serde_json::json!({
            "sampling": t.sampling_s / k,
            "targets": t.targets_s / k,
            "waiting_for_batch": t.waiting_s / k,
            "inputs": t.inputs_s / k,
            "forward_backward": t.forward_backward_s / k,
            "optimizer": t.optimizer_s / k,
        })
    };
    let median = times.get(times.len() / 2).copied().unwrap_or(f64::NAN);
    println!(
        "{}",
        serde_json::json!({
            "hidden_width": config.hidden_width,
            "layers": config.layers,
            "batch": config.samples_per_batch,
            "contrastive": config.contrastive_samples,
            "median_step_s": median,
            "steps_per_s": 1.0 / median,
            "threads": rayon::current_num_threads(),
            "mean_split_s": split,
        })
    );
    Ok(())
}
