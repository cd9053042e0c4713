//! `usanet eval`: the planner evaluation harness on a scene and its trained map; shared
//! loaders for `usanet plan`.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use anyhow::Context;
use clap::Args;
use usanet::eval::{
    HarnessConfig, HarnessInputs, baseline_grid, label_plain_queries, object_labels, oracle_field,
    read_queries, resolve_queries, run_harness,
};
use usanet::grid::OccupancyGrid;
use usanet::language::{GoalResolver, ResolverConfig, scene_candidates};
use usanet::map::{MapRecipe, ScanSubject, TrainedMap};
use usanet::physics::{PhysicsScene, RobotConfig};
use usanet::scene::{Scene, load_scene};
use usanet::sensor::{CaptureConfig, NoiseConfig, OccupancyConfig};
use usanet::store::ArtefactStore;

/// Which text encoder the map was trained with.
pub use crate::map_cmd::Encoder as MapEncoder;

/// [`QueryDecoding`](usanet::map::QueryDecoding) on the command line.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum QueryDecodingArg {
    /// The training target nearest the query text.
    Vocabulary,
    /// The query text's own embedding.
    Raw,
}

impl From<QueryDecodingArg> for usanet::map::QueryDecoding {
    fn from(a: QueryDecodingArg) -> Self {
        match a {
            QueryDecodingArg::Vocabulary => Self::Vocabulary,
            QueryDecodingArg::Raw => Self::Raw,
        }
    }
}

use crate::map_cmd::encoder as encoder_of;

/// Loads the map folder with the given text encoder.
pub fn load_map(dir: &Path, encoder: MapEncoder) -> anyhow::Result<TrainedMap> {
    TrainedMap::load(dir, encoder_of(encoder)?)
        .with_context(|| format!("loading the map {}", dir.display()))
}

/// The scene: `scene` when given, else the map's training source.
pub fn map_scene(
    map: &TrainedMap,
    scene: Option<&Path>,
    name: Option<&str>,
) -> anyhow::Result<(PathBuf, Scene)> {
    let path = scene.map_or_else(|| PathBuf::from(&map.meta().source), Path::to_path_buf);
    let loaded = load_scene(&path, name).with_context(|| {
        format!(
            "loading the scene {} (give --scene/--dataset when the map's source moved)",
            path.display()
        )
    })?;
    Ok((path, loaded))
}

/// The baseline's point-cloud occupancy grid: the [`MapRecipe`] scan of `scene` (the capture
/// `usanet train` makes: [`CaptureConfig::default`]) with `noise`, from the artefact store or
/// captured into it.
pub fn capture_baseline_grid(
    scene: &Scene,
    source: &Path,
    noise: &NoiseConfig,
    occupancy: &OccupancyConfig,
) -> anyhow::Result<OccupancyGrid> {
    let t = Instant::now();
    let recipe = MapRecipe {
        capture: CaptureConfig {
            noise: *noise,
            ..CaptureConfig::default()
        },
        ..MapRecipe::default()
    };
    let store = ArtefactStore::at(
        ArtefactStore::default_root()
            .context("no cache folder for the scan: set $HOME or $XDG_CACHE_HOME")?,
    );
    let scene = Arc::new(scene.clone());
    let source = source.display().to_string();
    let subject = ScanSubject {
        scene: &scene,
        source: &source,
        name: None,
    };
    let data = recipe
        .scan(subject, &store, &usanet::progress::Silent)?
        .data;
    let physics = PhysicsScene::new(&scene, RobotConfig::default())?;
    let (lo, hi) = physics.bounds();
    let grid = baseline_grid(
        &data,
        lo.truncate(),
        hi.truncate(),
        physics.floor_z(),
        occupancy.clone(),
    );
    eprintln!(
        "baseline grid from {} captured frames in {:.1} s",
        data.frames.len(),
        t.elapsed().as_secs_f64()
    );
    Ok(grid)
}

/// `usanet eval --scene SCENE --map MAP --out DIR`.
#[derive(Args, Debug)]
pub struct EvalArgs {
    /// The true scene (the one the map was trained on).
    #[arg(long)]
    scene: PathBuf,
    /// Scene name inside a multi-scene dataset config.
    #[arg(long)]
    name: Option<String>,
    /// Map folder written by `usanet train`.
    #[arg(long, required_unless_present = "oracle")]
    map: Option<PathBuf>,
    /// Plan on the exact scene instead of a map (the grid and gradient planners get the true
    /// SDF; similarity exp(-distance to the queried objects)): the planners' own quality.
    #[arg(long, conflicts_with = "map")]
    oracle: bool,
    /// Random start/goal pairs (Table I).
    #[arg(long)]
    pairs: Option<usize>,
    /// Queries file, one query a line: plain text ("go to the fridge"; its target labels are
    /// what the goal resolver, as in the env, takes it to mean in the true scene), or a JSON
    /// object with the target labels: {"text": "a place to take a nap", "labels": ["bed"],
    /// "kind": "use"} (kind optional). Blank lines and `#` comments are skipped. Default: "the
    /// <label>" for every label of the scene.
    #[arg(long)]
    queries: Option<PathBuf>,
    /// Also evaluate the shipped open-vocabulary paraphrases (assets/queries/paraphrases.jsonl,
    /// built in: at least two per furniture label, none naming its label) whose labels the
    /// scene has, on top of the queries ("the <label>" by default); the report splits success
    /// and SPL into label queries and paraphrases.
    #[arg(long)]
    paraphrases: bool,
    /// Also evaluate instance and room goals drawn from the scene's ground truth ("the lamp
    /// next to the bed", "the plant in the bedroom", "go to the kitchen"; rooms where the
    /// scene knows them): success is reaching that object, or stopping inside that room.
    #[arg(long)]
    instance_and_room_goals: bool,
    /// Seed of the pairs and query starts.
    #[arg(long)]
    seed: Option<u64>,
    /// Harness config JSON (see `usanet::eval::HarnessConfig`); flags override it.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Capture noise of the baseline's point cloud (default: the map's).
    #[arg(long)]
    noise: Option<String>,
    /// Text encoder the map was trained with.
    #[arg(long, value_enum, default_value = "minilm")]
    encoder: MapEncoder,
    /// How the map decodes a query: into its training vocabulary (the target nearest the
    /// text), or the text's raw embedding (the paper's cosine).
    #[arg(long, value_enum, default_value = "vocabulary")]
    query_decoding: QueryDecodingArg,
    /// Output folder (report.md, report.json, PNGs).
    #[arg(long)]
    out: PathBuf,
}

/// Runs `usanet eval`.
pub fn run(args: EvalArgs) -> anyhow::Result<()> {
    let mut config = match &args.config {
        Some(p) => {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            serde_json::from_str::<HarnessConfig>(&text)
                .with_context(|| format!("{}: not a harness config", p.display()))?
        }
        None => HarnessConfig::default(),
    };
    if let Some(n) = args.pairs {
        config.pairs = n;
    }
    if let Some(s) = args.seed {
        config.seed = s;
    }
    if args.paraphrases {
        config.paraphrases = true;
    }
    if args.instance_and_room_goals {
        config.instance_and_room_goals = true;
    }
    let scene = load_scene(&args.scene, args.name.as_deref())
        .with_context(|| format!("loading the scene {}", args.scene.display()))?;
    if let Some(q) = &args.queries {
        // Plain lines ("go to the fridge") get their labels from the goal resolver over the
        // true scene's labels: what the env would take the text to mean.
        let queries = read_queries(q, &object_labels(&scene))?;
        if queries.iter().any(|q| q.labels.is_none()) {
            let encoder = encoder_of(args.encoder)?;
            let resolver = GoalResolver::new(
                &scene_candidates(&scene),
                encoder.as_ref(),
                ResolverConfig::default(),
            )?;
            config.queries = label_plain_queries(&queries, &resolver, encoder.as_ref())
                .with_context(|| format!("resolving the queries of {}", q.display()))?;
        } else {
            config.queries = queries;
        }
    }
    let scene_name = args
        .name
        .clone()
        .or_else(|| {
            args.scene
                .file_name()
                .and_then(|f| f.to_str())
                .map(|f| f.split('.').next().unwrap_or(f).to_string())
        })
        .unwrap_or_else(|| "scene".into());
    // The queries and their targets, checked before the slow parts.
    let queries = resolve_queries(&scene, &scene_name, &config)?;
    eprintln!(
        "{} queries ({} paraphrases)",
        queries.len(),
        queries.iter().filter(|q| q.paraphrase).count()
    );
    // The baseline's capture noise: --noise, else the map's, else realsense.
    let noise = NoiseConfig::preset(args.noise.as_deref().unwrap_or("realsense"))?;
    let t = Instant::now();
    let report = match &args.map {
        Some(dir) => {
            let map = load_map(dir, args.encoder)?.with_query_decoding(args.query_decoding.into());
            let noise = match &args.noise {
                Some(_) => noise,
                None => map.meta().noise.unwrap_or(noise),
            };
            let grid = capture_baseline_grid(&scene, &args.scene, &noise, &config.occupancy)?;
            let inputs = HarnessInputs {
                scene_name,
                scene: &scene,
                map: &map,
                baseline_grid: &grid,
            };
            run_harness(&inputs, &config, &crate::progress::Bars::new())?
        }
        None => {
            // The oracle scores each query by its target labels (a paraphrase names none).
            let field = oracle_field(&scene, &queries)?;
            let grid = capture_baseline_grid(&scene, &args.scene, &noise, &config.occupancy)?;
            let inputs = HarnessInputs {
                scene_name: format!("{scene_name} (oracle: exact SDF)"),
                scene: &scene,
                map: &field,
                baseline_grid: &grid,
            };
            run_harness(&inputs, &config, &crate::progress::Bars::new())?
        }
    };
    let files = report.write_to(&args.out)?;
    eprintln!("evaluated in {:.1} s", t.elapsed().as_secs_f64());
    for f in files {
        println!("{}", f.display());
    }
    Ok(())
}
