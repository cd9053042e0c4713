//! [`run_demo`]: scene → noisy RGB-D capture → SDF-bias curve → USA-Net map → map evaluation
//! → paths to queries → pictures → planner evaluation → expert rollout → report.
//!
//! Each step is a stage of a [`StageRunner`]: it shows a spinner (or the library's own
//! progress bar) and its time; when one fails, the stages that need its result are recorded
//! as skipped with the reason, and the others still run.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use super::error::Result;
use crate::embed::{EncoderFallback, ResolvedEncoder, resolve_encoder};
use crate::map::{MapRecipe, Scan, ScanSubject, TrainedMap};
use crate::math::{Vec2, Vec3};
use crate::physics::{PhysicsScene, RobotConfig};
use crate::plan::{Goal, GridPlanner, GridPlannerConfig, Planner};
use crate::scene::generate::{GeneratorConfig, Preset};
use crate::scene::{GroundTruth, Scene, load_scene};
use crate::sensor::{LinePlot, SdfBias, Series, expected_nearest_distance};
use crate::store::{ArtefactKey, ArtefactKind, ArtefactStore};

use super::pictures::{
    PATH_COLORS, Raster, TopViewPath, finite_range, write_heat_map, write_side_by_side,
    write_top_view,
};
use super::{
    BiasSummary, CacheSummary, CaptureSummary, DemoConfig, DemoError, DemoReport, PathSummary,
    Picture, PlannerEvalSummary, RolloutSummary, SceneSummary, Stage, StageContext, StageRunner,
    TrainingSummary, write_report,
};

/// The shipped apartment, relative to the crate root.
pub const DEFAULT_SCENE: &str = "assets/apartment/apartment_1.scene_dataset_config.json";
/// Its scene name.
pub const DEFAULT_SCENE_NAME: &str = "apartment_1";

/// How the demo runs (what is not part of the experiment's config).
#[derive(Debug)]
pub struct DemoOptions {
    /// Scene path (`None`: the shipped apartment, regenerated into the store by the
    /// procedural generator when the crate's `assets/` folder is not there).
    pub scene: Option<PathBuf>,
    /// Scene name inside a multi-scene dataset config.
    pub scene_name: Option<String>,
    /// Report folder.
    pub out: PathBuf,
    /// Where generated scenes, captures and maps are kept (the store the env's map expert
    /// uses too).
    pub cache: ArtefactStore,
    /// `default`, `quick` or `custom`, for the report.
    pub profile: String,
}

impl DemoOptions {
    /// Report into `out` on the shipped apartment, with the default store; change fields or
    /// use the `with_*` methods for the rest.
    ///
    /// # Errors
    /// [`DemoError::NoCacheDir`] when no store folder can be chosen.
    pub fn new(out: impl Into<PathBuf>) -> Result<Self, DemoError> {
        Ok(Self {
            scene: None,
            scene_name: None,
            out: out.into(),
            cache: ArtefactStore::at(ArtefactStore::default_root().ok_or(DemoError::NoCacheDir)?),
            profile: "custom".into(),
        })
    }

    /// Runs on the scene at `path` (`name`: the scene inside a multi-scene dataset config).
    pub fn with_scene(mut self, path: impl Into<PathBuf>, name: Option<&str>) -> Self {
        self.scene = Some(path.into());
        self.scene_name = name.map(String::from);
        self
    }

    /// Keeps scenes, captures and maps in `store`.
    pub fn with_cache(mut self, store: ArtefactStore) -> Self {
        self.cache = store;
        self
    }
}

/// The scene, ready for every stage.
struct SceneStage {
    scene: Arc<Scene>,
    path: PathBuf,
    name: Option<String>,
    key: ArtefactKey,
    truth: GroundTruth,
    physics: PhysicsScene,
}

impl SceneStage {
    /// What the recipe scans.
    fn subject<'a>(&'a self, source: &'a str) -> ScanSubject<'a> {
        ScanSubject {
            scene: &self.scene,
            source,
            name: self.name.as_deref(),
        }
    }
}

fn default_scene(store: &ArtefactStore, note: &mut dyn FnMut(String)) -> Result<PathBuf> {
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join(DEFAULT_SCENE);
    if shipped.is_file() {
        return Ok(shipped);
    }
    // The shipped assets are what the generator writes for this config (a test checks the
    // bytes), so a binary run away from its checkout regenerates them.
    let config = GeneratorConfig {
        preset: Preset::Apartment,
        seed: 1,
        ..GeneratorConfig::default()
    };
    let file = format!("{}.scene_dataset_config.json", config.scene_name());
    let key = Scene::default()
        .content_key()
        .derive("generated scene", &config)
        .map_err(|e| DemoError::InvalidConfig {
            field: "scene",
            message: format!("the generator config cannot be hashed: {e}"),
        })?;
    if let Some(dir) = store.lookup(ArtefactKind::Scene, &key) {
        return Ok(dir.join(file));
    }
    note(format!(
        "{} not found; generating the same apartment (preset apartment, seed 1)",
        shipped.display()
    ));
    let generated = crate::scene::generate::generate(&config)?;
    let dir = store.publish(ArtefactKind::Scene, &key, |tmp| {
        crate::scene::generate::write_dataset(&generated, tmp, false, &crate::progress::Silent)
            .map(|_| ())
            .map_err(DemoError::from)
    })?;
    Ok(dir.join(file))
}

fn scene_stage(options: &DemoOptions, note: &mut dyn FnMut(String)) -> Result<SceneStage> {
    let (path, name) = match &options.scene {
        Some(p) => (p.clone(), options.scene_name.clone()),
        None => (
            default_scene(&options.cache, note)?,
            Some(
                options
                    .scene_name
                    .clone()
                    .unwrap_or_else(|| DEFAULT_SCENE_NAME.into()),
            ),
        ),
    };
    let scene = load_scene(&path, name.as_deref())?;
    if scene.objects.is_empty() {
        return Err(DemoError::EmptyScene { path });
    }
    let key = scene.content_key();
    let truth = GroundTruth::new(&scene)?;
    let physics = PhysicsScene::new(&scene, RobotConfig::default())?;
    Ok(SceneStage {
        scene: Arc::new(scene),
        path,
        name,
        key,
        truth,
        physics,
    })
}

/// The recipe the demo's config describes, with the encoder it resolved.
fn recipe(config: &DemoConfig, encoder: Option<&ResolvedEncoder>) -> MapRecipe {
    MapRecipe {
        capture: config.capture.clone(),
        map: config.map.clone(),
        encoder: encoder.map_or_else(|| config.encoder.clone(), |e| e.config.clone()),
    }
}

fn capture_stage(
    s: &SceneStage,
    config: &DemoConfig,
    store: &ArtefactStore,
    ctx: &mut StageContext,
) -> Result<(Scan, CaptureSummary)> {
    let source = s.path.display().to_string();
    // Cached or not, training reads the frames back from the stored dataset (depth quantised
    // to millimetres), so a rerun trains on exactly the same data.
    let scan = recipe(config, None).scan(s.subject(&source), store, ctx.progress())?;
    if scan.record.reused {
        ctx.note(format!(
            "reusing the cached capture {}",
            scan.record.dir.display()
        ));
        ctx.mark_cached();
    }
    let c = &config.capture;
    let summary = CaptureSummary {
        frames: scan.data.frames.len(),
        points: scan.points,
        width: c.width,
        height: c.height,
        noise: c.noise,
        cached: scan.record.reused,
        key: scan.record.key.to_string(),
        dir: scan.record.dir.display().to_string(),
    };
    Ok((scan, summary))
}

fn bias_stage(config: &DemoConfig, out: &Path) -> Result<(BiasSummary, Picture)> {
    let b = &config.bias;
    let est = SdfBias::from_noise(&config.capture.noise, b.typical_depth_m, b.points_per_m2)?;
    let ns = crate::sensor::log_spaced_counts(b.max_points, 20.0);
    let mut curve = Vec::with_capacity(ns.len());
    for n in ns {
        let e = expected_nearest_distance(est.sigma_c_m, b.distance_m, n)?;
        curve.push([n as f64, b.distance_m - e]);
    }
    let file = "bias.png";
    LinePlot {
        width: 720,
        height: 480,
        series: vec![Series {
            points: curve.iter().map(|p| (p[0], p[1])).collect(),
            rgb: [30, 90, 200],
            line: true,
        }],
    }
    .save_png(&out.join(file))?;
    let summary = BiasSummary {
        sigma_c_m: est.sigma_c_m,
        sigma_d_m: est.sigma_d_m,
        sigma_p_m: est.sigma_p_m,
        points: est.points,
        distance_m: b.distance_m,
        correction_m: est.correction_m(b.distance_m)?,
        curve,
    };
    let picture = Picture {
        file: file.into(),
        title: "SDF bias curve".into(),
        caption: format!(
            "Expected SDF underestimate (metres, y) of a point {} m from a surface against the \
             number of noisy points near it (log x), sigma_C = {:.4} m.",
            b.distance_m, est.sigma_c_m
        ),
    };
    Ok((summary, picture))
}

fn network_name(c: &crate::map::MapConfig) -> String {
    let enc = serde_json::to_value(&c.encoding)
        .ok()
        .and_then(|v| v.get("type").and_then(|t| t.as_str()).map(String::from))
        .unwrap_or_else(|| "encoding".into());
    format!("{enc} encoding, {} layers of {}", c.layers, c.hidden_width)
}

fn train_stage(
    scan: &Scan,
    enc: &ResolvedEncoder,
    config: &DemoConfig,
    options: &DemoOptions,
    ctx: &mut StageContext,
) -> Result<(TrainedMap, TrainingSummary)> {
    let built = recipe(config, Some(enc)).train(scan, &options.cache, ctx.progress())?;
    if built.record.reused {
        ctx.note(format!(
            "reusing the cached map {}",
            built.record.dir.display()
        ));
        ctx.mark_cached();
    }
    let summary = TrainingSummary {
        steps: built.meta.step,
        seconds: built.training_seconds.unwrap_or(0.0),
        steps_per_s: built
            .training_seconds
            .map(|t| config.map.steps as f64 / t.max(1e-9)),
        final_loss: built.meta.last_loss,
        network: network_name(&config.map),
        cached: built.record.reused,
        key: built.record.key.to_string(),
        dir: built.record.dir.display().to_string(),
    };
    Ok((built.map, summary))
}

fn label_distance(s: &SceneStage, query: &str, goal: Vec2) -> Result<Option<f32>> {
    let q = query.trim().to_lowercase();
    let objects: Vec<_> = s
        .scene
        .objects
        .iter()
        .filter(|o| o.label.to_lowercase() == q)
        .collect();
    if objects.is_empty() {
        return Ok(None);
    }
    let truth = GroundTruth::of_objects(objects)?;
    let floor = s.truth.floor_z();
    let d = [0.1f32, 0.5, 1.0]
        .iter()
        .map(|h| {
            truth
                .distance(Vec3::new(goal.x, goal.y, floor + h))
                .distance_m()
        })
        .fold(f32::INFINITY, f32::min);
    Ok(Some(d))
}

/// The scan position whose free region on `grid` is largest (the map may block some scan
/// positions that the true scene leaves free).
fn pick_start(grid: &crate::grid::OccupancyGrid, poses: &[Vec2]) -> Option<Vec2> {
    let step = (poses.len() / 24).max(1);
    poses
        .iter()
        .step_by(step)
        .filter_map(|&p| {
            let cell = grid.cell_at(p).filter(|&c| grid.is_free(c))?;
            let size = crate::grid::reachable_from(grid, cell)
                .data
                .iter()
                .filter(|&&r| r)
                .count();
            Some((size, p))
        })
        .max_by_key(|(size, _)| *size)
        .map(|(_, p)| p)
}

fn paths_stage(
    s: &SceneStage,
    map: &TrainedMap,
    poses: &[Vec2],
    config: &DemoConfig,
    ctx: &mut StageContext,
) -> Result<(Vec<PathSummary>, Vec2)> {
    let (lo, hi) = s.truth.bounds();
    let planner_config = GridPlannerConfig::default();
    let name = format!(
        "grid {:.0} cm on the USA-Net map",
        planner_config.cell_m * 100.0
    );
    let planner = GridPlanner::new(
        map,
        lo.truncate(),
        hi.truncate(),
        s.truth.floor_z(),
        planner_config,
    )?;
    // A map that blocks every start, or every goal, is a result (of too little training),
    // not a failure of the stage: the report says so.
    let Some(start) = pick_start(planner.grid(), poses) else {
        ctx.note(
            "no path: every scan position is occupied on the map's grid (the map is not \
             trained enough)",
        );
        return Ok((Vec::new(), poses.first().copied().unwrap_or(Vec2::ZERO)));
    };
    let mut out = Vec::new();
    for q in &config.queries {
        ctx.progress().status(q);
        match planner.plan(start, &Goal::Query(q.clone())) {
            Ok(path) => {
                let collision_free = s
                    .physics
                    .first_collision_along(&path.as_arrays())?
                    .is_none();
                let goal_to_label_m = label_distance(s, q, path.goal)?;
                out.push(PathSummary {
                    query: q.clone(),
                    planner: name.clone(),
                    start: [start.x, start.y],
                    goal: [path.goal.x, path.goal.y],
                    length_m: path.length_m(),
                    waypoints: path.as_arrays(),
                    goal_to_label_m,
                    success: goal_to_label_m.is_some_and(|d| d <= 1.0),
                    collision_free,
                });
            }
            Err(e) => ctx.note(format!("no path to {q:?}: {e}")),
        }
    }
    Ok((out, start))
}

fn slug(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '_'
            }
        })
        .collect()
}

fn pictures_stage(
    s: &SceneStage,
    map: Option<&TrainedMap>,
    paths: &[PathSummary],
    start: Option<Vec2>,
    config: &DemoConfig,
    out: &Path,
    ctx: &mut StageContext,
) -> Result<Vec<Picture>> {
    let (lo, hi) = s.truth.bounds();
    let raster = Raster::covering(lo.truncate(), hi.truncate(), config.picture_cell_m);
    let z = s.truth.floor_z() + config.slice_height_m;
    let pts = raster.points(z);
    let truth: Vec<f32> = s
        .truth
        .distances(&pts)
        .iter()
        .map(|d| d.signed_distance_m)
        .collect();
    let mut pics = Vec::new();
    let drawn: Vec<TopViewPath> = paths
        .iter()
        .zip(PATH_COLORS.iter().cycle())
        .map(|(p, rgb)| TopViewPath {
            waypoints: p.waypoints.iter().map(|w| Vec2::from(*w)).collect(),
            rgb: *rgb,
        })
        .collect();
    write_top_view(
        &out.join("top_view.png"),
        &raster,
        &truth,
        RobotConfig::default().bounding_radius_m(),
        &drawn,
        start,
    )?;
    let legend: Vec<String> = paths
        .iter()
        .zip(
            ["red", "blue", "green", "orange", "purple", "teal"]
                .iter()
                .cycle(),
        )
        .map(|(p, c)| format!("{c}: \"{}\" ({:.1} m)", p.query, p.length_m))
        .collect();
    pics.push(Picture {
        file: "top_view.png".into(),
        title: "Scene top view with paths".into(),
        caption: format!(
            "The exact scene {:.2} m above the floor (black: surfaces, grey: closer than the \
             robot radius), the start (black dot) and the grid planner's paths on the trained \
             map{}{}.",
            config.slice_height_m,
            if legend.is_empty() { "" } else { ": " },
            legend.join(", ")
        ),
    });
    write_heat_map(
        &out.join("sdf_truth.png"),
        &raster,
        &truth,
        0.0,
        1.5,
        &truth,
    )?;
    pics.push(Picture {
        file: "sdf_truth.png".into(),
        title: "Exact SDF slice".into(),
        caption: format!(
            "Distance to the nearest surface {:.2} m above the floor, 0 (blue) to 1.5 m (red).",
            config.slice_height_m
        ),
    });
    let Some(map) = map else {
        ctx.note("no trained map: only the exact scene is drawn");
        return Ok(pics);
    };
    ctx.progress().status("SDF slice");
    let sdf = map.try_sdf(&pts)?;
    write_heat_map(&out.join("sdf_slice.png"), &raster, &sdf, 0.0, 1.5, &truth)?;
    pics.push(Picture {
        file: "sdf_slice.png".into(),
        title: "SDF slice of the map".into(),
        caption: "The trained map's SDF at the same height and scale (exact surfaces in \
                  black); compare with the exact slice."
            .into(),
    });
    let mut first_similarity = None;
    for q in &config.queries {
        ctx.progress().status(&format!("similarity to {q:?}"));
        let sim = map.try_similarity(&pts, q)?;
        let (a, b) = finite_range(&sim);
        let file = format!("similarity_{}.png", slug(q));
        write_heat_map(&out.join(&file), &raster, &sim, a, b, &truth)?;
        if first_similarity.is_none() {
            first_similarity = Some((file.clone(), q.clone()));
        }
        pics.push(Picture {
            file,
            title: format!("Similarity to \"{q}\""),
            caption: format!(
                "Cosine similarity of the map's embedding to the text \"{q}\" {:.2} m above \
                 the floor, {a:.3} (blue) to {b:.3} (red).",
                config.slice_height_m
            ),
        });
    }
    if let Some((sim, q)) = first_similarity {
        let (top, slice, sim) = (
            out.join("top_view.png"),
            out.join("sdf_slice.png"),
            out.join(&sim),
        );
        write_side_by_side(&out.join("overview.png"), &[&top, &slice, &sim])?;
        pics.insert(
            0,
            Picture {
                file: "overview.png".into(),
                title: "Overview".into(),
                caption: format!(
                    "Left to right: the top view with paths, the map's SDF slice, its \
                     similarity to \"{q}\"."
                ),
            },
        );
    }
    Ok(pics)
}

fn planner_eval_stage(
    s: &SceneStage,
    map: &TrainedMap,
    scan: &Scan,
    config: &DemoConfig,
    options: &DemoOptions,
    ctx: &mut StageContext,
) -> Result<(PlannerEvalSummary, Vec<Picture>)> {
    let (lo, hi) = s.physics.bounds();
    ctx.progress().status("baseline occupancy grid");
    let grid = crate::eval::baseline_grid(
        &scan.data,
        lo.truncate(),
        hi.truncate(),
        s.physics.floor_z(),
        config.planners.occupancy.clone(),
    );
    let inputs = crate::eval::HarnessInputs {
        scene_name: s
            .name
            .clone()
            .unwrap_or_else(|| s.path.display().to_string()),
        scene: &s.scene,
        map,
        baseline_grid: &grid,
    };
    let report = crate::eval::run_harness(&inputs, &config.planners, ctx.progress())?;
    let dir = options.out.join("planners");
    let files = report.write_to(&dir)?;
    let pictures = files
        .iter()
        .filter(|f| f.extension().is_some_and(|e| e == "png"))
        .filter_map(|f| f.file_name().map(|n| n.to_string_lossy().into_owned()))
        .map(|name| Picture {
            title: format!(
                "Planner evaluation: {}",
                name.trim_end_matches(".png").replace('_', " ")
            ),
            caption: "Written by the evaluation harness (`usanet eval`); its own report is in \
                      `planners/report.md`."
                .into(),
            file: format!("planners/{name}"),
        })
        .collect();
    for row in &report.planners {
        ctx.note(format!(
            "{}: length ratio {}, success {}, collision rate {:.3}",
            row.name,
            row.length_ratio
                .map(|v| format!("{v:.3}"))
                .unwrap_or_else(|| "n/a".into()),
            row.success
                .map(|v| format!("{v:.2}"))
                .unwrap_or_else(|| "n/a".into()),
            row.collision_rate
        ));
    }
    let summary = PlannerEvalSummary {
        markdown: report.markdown(),
        scene: report.scene,
        free_cells: report.free_cells,
        planners: report.planners,
        free_space_closed: report.free_space_closed,
        free_space_opened: report.free_space_opened,
    };
    Ok((summary, pictures))
}

fn rollout_stage(
    s: &SceneStage,
    map: Option<&TrainedMap>,
    resolved: Option<&ResolvedEncoder>,
    config: &DemoConfig,
    ctx: &mut StageContext,
) -> Result<RolloutSummary> {
    let r = &config.rollout;
    let mut spec = crate::env::EnvSpec::find(&r.env_id, &crate::env::EnvSpec::shipped_dir())?
        .with_scene(s.path.clone(), s.name.clone());
    // The demo's own encoder (MiniLM, or the fallback it announced), not a second load.
    let encoder = match resolved {
        Some(e) => {
            spec.encoder = e.config.clone();
            e.embedder.clone()
        }
        None => crate::env::encoder_for(&spec.id, &spec.encoder)?,
    };
    let run = |scene_ctx: std::sync::Arc<crate::env::SceneContext>,
               ctx: &mut StageContext|
     -> Result<crate::env::RolloutReport> {
        let mut env = crate::env::NavEnv::with_context(spec.clone(), scene_ctx, encoder.clone());
        crate::env::rollout_env(
            &mut env,
            crate::env::RolloutPolicy::Expert,
            r.episodes,
            r.seed,
            ctx.counting(r.episodes as u64),
        )
        .map_err(DemoError::from)
    };
    let mut on_map = None;
    // On the demo's map first (what the product does), then on the exact scene (the oracle).
    if let Some(m) = map {
        ctx.progress().status("building the env on the map");
        let scene_ctx = crate::env::SceneContext::from_scene_with_map(
            (*s.scene).clone(),
            &spec,
            m,
            "of the demo",
        )?;
        let report = run(scene_ctx, ctx)?;
        ctx.note(rollout_note("the map", &report));
        on_map = Some(report);
    }
    ctx.progress().status("building the env on the exact scene");
    let oracle_spec = crate::env::EnvSpec {
        expert: crate::env::ExpertSpec {
            source: crate::env::ExpertSource::GroundTruth,
            ..spec.expert.clone()
        },
        ..spec.clone()
    };
    let scene_ctx = crate::env::SceneContext::from_scene((*s.scene).clone(), &oracle_spec)?;
    let oracle = run(scene_ctx, ctx)?;
    ctx.note(rollout_note("the exact scene (oracle)", &oracle));
    Ok(RolloutSummary {
        map: on_map,
        oracle,
    })
}

/// One line on a rollout.
fn rollout_note(on: &str, report: &crate::env::RolloutReport) -> String {
    format!(
        "{} episodes of {} planning on {on} ({}): success {:.2}, SPL {:.2}, episodes with a \
         contact {:.2}, contact steps {:.3}",
        report.episodes,
        report.env,
        report.planner,
        report.success,
        report.spl,
        report.contact_episode_rate,
        report.collision_rate
    )
}

/// Runs the whole demo and writes `report.md`, `report.html`, `report.json` and the pictures
/// into `options.out`, telling `progress` how each stage goes (the binary draws bars;
/// [`crate::progress::Silent`] draws nothing). Stage failures are recorded in the report, not
/// returned.
///
/// # Errors
/// [`DemoError`] when the config is invalid or the report folder cannot be written.
pub fn run_demo(
    config: &DemoConfig,
    options: DemoOptions,
    progress: &dyn crate::progress::Progress,
) -> Result<DemoReport, DemoError> {
    config.validate()?;
    let t0 = Instant::now();
    let out = options.out.clone();
    std::fs::create_dir_all(&out).map_err(DemoError::io(&out))?;
    let mut runner = StageRunner::new(Stage::ALL.len(), progress);

    let scene = runner.run(Stage::Scene, |ctx| {
        let mut notes = Vec::new();
        let s = scene_stage(&options, &mut |n| notes.push(n));
        for n in notes {
            ctx.note(n);
        }
        s
    });
    let encoder = runner.run(Stage::TextEncoder, |ctx| {
        let mut notes = Vec::new();
        let r = resolve_encoder(
            &config.encoder,
            EncoderFallback::allowed(config.allow_encoder_fallback),
            &mut |n| notes.push(n),
        );
        for n in notes {
            ctx.note(n);
        }
        r
    });
    let mut capture_summary = None;
    let capture = match &scene {
        Some(s) => runner.run(Stage::Capture, |ctx| {
            let (c, summary) = capture_stage(s, config, &options.cache, ctx)?;
            capture_summary = Some(summary);
            Ok::<_, DemoError>(c)
        }),
        None => {
            runner.skip(Stage::Capture, "needs the scene, which failed to load");
            None
        }
    };
    let mut pictures = Vec::new();
    let bias = runner.run(Stage::BiasCurve, |_| {
        let (b, pic) = bias_stage(config, &out)?;
        pictures.push(pic);
        Ok::<_, DemoError>(b)
    });
    let mut training = None;
    let map = match (&capture, &encoder) {
        (Some(c), Some(e)) => runner.run(Stage::TrainMap, |ctx| {
            let (m, s) = train_stage(c, e, config, &options, ctx)?;
            training = Some(s);
            Ok::<_, DemoError>(m)
        }),
        (None, _) => {
            runner.skip(Stage::TrainMap, "needs the capture, which did not run");
            None
        }
        (_, None) => {
            runner.skip(Stage::TrainMap, "needs the text encoder, which failed");
            None
        }
    };
    let map_eval = match (&scene, &map) {
        (Some(s), Some(m)) => runner.run(Stage::MapEval, |_| {
            crate::eval::evaluate_map(m, &s.scene, &config.map_eval)
        }),
        _ => {
            runner.skip(Stage::MapEval, "needs the trained map");
            None
        }
    };
    let (paths, start) = match (&scene, &map, &capture) {
        (Some(s), Some(m), Some(c)) => runner
            .run(Stage::Paths, |ctx| paths_stage(s, m, &c.poses, config, ctx))
            .map(|(p, st)| (p, Some(st)))
            .unwrap_or_default(),
        _ => {
            runner.skip(Stage::Paths, "needs the trained map");
            (Vec::new(), None)
        }
    };
    match &scene {
        Some(s) => {
            if let Some(p) = runner.run(Stage::Pictures, |ctx| {
                pictures_stage(s, map.as_ref(), &paths, start, config, &out, ctx)
            }) {
                pictures.extend(p);
            }
        }
        None => runner.skip(Stage::Pictures, "needs the scene"),
    }
    let planners = match (&scene, &map, &capture) {
        (Some(s), Some(m), Some(c)) => runner.run(Stage::PlannerEval, |ctx| {
            let (summary, pics) = planner_eval_stage(s, m, c, config, &options, ctx)?;
            pictures.extend(pics);
            Ok::<_, DemoError>(summary)
        }),
        _ => {
            runner.skip(Stage::PlannerEval, "needs the trained map and the capture");
            None
        }
    };
    let rollout = match &scene {
        Some(s) => runner.run(Stage::Rollout, |ctx| {
            rollout_stage(s, map.as_ref(), encoder.as_ref(), config, ctx)
        }),
        None => {
            runner.skip(Stage::Rollout, "needs the scene");
            None
        }
    };

    let report = DemoReport {
        usanet_version: env!("CARGO_PKG_VERSION").into(),
        profile: options.profile.clone(),
        total_seconds: t0.elapsed().as_secs_f64(),
        threads: rayon::current_num_threads(),
        cache: CacheSummary {
            dir: options.cache.root().display().to_string(),
            reuse: options.cache.reuses(),
        },
        stages: runner.into_records(),
        scene: scene.as_ref().map(|s| SceneSummary {
            source: s.path.display().to_string(),
            name: s.name.clone(),
            objects: s.scene.objects.len(),
            triangles: s.scene.triangle_count(),
            labels: s.scene.labels(),
            key: s.key.to_string(),
        }),
        encoder: encoder.as_ref().map(|e| e.summary.clone()),
        capture: capture_summary,
        bias,
        training,
        map_eval,
        paths,
        planners,
        rollout,
        pictures,
        config: config.clone(),
    };
    write_report(&out, &report)?;
    Ok(report)
}
