//! `usanet plan MAP --from X,Y (--to X,Y | --query TEXT) --planner ...`: one plan on a trained
//! map.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, bail};
use clap::{Args, ValueEnum};
use usanet::eval::write_paths_png;
use usanet::math::Vec2;
use usanet::physics::{PhysicsScene, RobotConfig};
use usanet::plan::{
    BaselinePlanner, Goal, GradientPlanner, GradientPlannerConfig, GridPlanner, GridPlannerConfig,
    Planner,
};

use crate::eval_cmd::{MapEncoder, capture_baseline_grid, load_map, map_scene};

/// Which planner.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum PlannerKind {
    /// A* + line of sight on the point-cloud occupancy grid (needs the scene to re-capture).
    Baseline,
    /// A* + line of sight on an occupancy grid from the map's SDF.
    Grid,
    /// The grid path optimised through the map with Adam.
    Gradient,
}

/// `usanet plan`.
#[derive(Args, Debug)]
pub struct PlanArgs {
    /// Map folder written by `usanet train`.
    map: PathBuf,
    /// Start `X,Y`, metres.
    #[arg(long, value_parser = parse_point, allow_hyphen_values = true)]
    from: Vec2,
    /// Goal `X,Y`, metres.
    #[arg(long, value_parser = parse_point, allow_hyphen_values = true, conflicts_with = "query")]
    to: Option<Vec2>,
    /// Text goal ("the sofa").
    #[arg(long)]
    query: Option<String>,
    /// Planner.
    #[arg(long, value_enum, default_value = "grid")]
    planner: PlannerKind,
    /// Grid cell size, metres (grid planner).
    #[arg(long, default_value_t = 0.1)]
    cell: f32,
    /// Move a start or goal the planner's map calls occupied to the nearest free cell within
    /// this distance, metres (as `usanet eval`).
    #[arg(long, default_value_t = 0.5)]
    snap: f32,
    /// The true scene: re-captured for the baseline, and the path is checked against it
    /// (default: the map's training source when it loads; grid and gradient planners need only
    /// the map folder).
    #[arg(long)]
    dataset: Option<PathBuf>,
    /// Scene name inside a multi-scene dataset config.
    #[arg(long)]
    name: Option<String>,
    /// Text encoder the map was trained with.
    #[arg(long, value_enum, default_value = "minilm")]
    encoder: MapEncoder,
    /// Grid planner config JSON (see `usanet::plan::GridPlannerConfig`: radius, heights,
    /// traversability); `--cell` and `--snap` override it.
    #[arg(long)]
    grid_config: Option<PathBuf>,
    /// Draw the grid planner's fine traversability grid into this PNG, one colour per
    /// evidence: white free, grey blocked by the SDF, red by the scan's obstacle points, blue
    /// blocked by the SDF but carved free by the scan; darker where the true scene blocks the
    /// robot (grid planner; needs the scene).
    #[arg(long)]
    evidence_png: Option<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
    /// Draw the planner's grid and the path into this PNG.
    #[arg(long)]
    png: Option<PathBuf>,
}

fn parse_point(s: &str) -> Result<Vec2, String> {
    let (x, y) = s
        .split_once(',')
        .ok_or_else(|| format!("expected X,Y (metres), found {s:?}"))?;
    let p = |v: &str| {
        v.trim()
            .parse::<f32>()
            .ok()
            .filter(|f| f.is_finite())
            .ok_or_else(|| format!("expected X,Y (metres), found {s:?}"))
    };
    Ok(Vec2::new(p(x)?, p(y)?))
}

/// The fine traversability grid as a picture (north up), one colour per evidence.
fn write_evidence_png(
    file: &std::path::Path,
    evidence: &usanet::grid::Grid2<usanet::plan::CellEvidence>,
    truth: Option<&usanet::grid::OccupancyGrid>,
) -> anyhow::Result<()> {
    use usanet::plan::CellEvidence;
    let (w, h) = (evidence.width as u32, evidence.height as u32);
    let image = image::RgbImage::from_fn(w, h, |x, y| {
        let cell = (x as usize, (h - 1 - y) as usize);
        let rgb: [u8; 3] = match evidence.get(cell) {
            Some(CellEvidence::Free) => [255, 255, 255],
            Some(CellEvidence::Sdf) => [150, 150, 150],
            Some(CellEvidence::Hits) => [230, 60, 60],
            Some(CellEvidence::CarvedOpen) => [80, 130, 240],
            None => [0, 0, 0],
        };
        // Darker where the true scene blocks the robot.
        let p = evidence.cell_center(cell);
        let blocked = truth.is_some_and(|t| t.cell_at(p).is_none_or(|c| !t.is_free(c)));
        image::Rgb(if blocked { rgb.map(|v| v / 3) } else { rgb })
    });
    usanet::viz::save_png(&image, file).with_context(|| format!("writing {}", file.display()))
}

/// The grid planner config of `--grid-config`, or the default.
fn grid_config(path: Option<&std::path::Path>) -> anyhow::Result<GridPlannerConfig> {
    let Some(path) = path else {
        return Ok(GridPlannerConfig::default());
    };
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text)
        .with_context(|| format!("{}: not a grid planner config", path.display()))
}

/// Runs `usanet plan`.
pub fn run(args: PlanArgs) -> anyhow::Result<()> {
    let goal = match (&args.to, &args.query) {
        (Some(p), None) => Goal::Point(*p),
        (None, Some(q)) => Goal::Query(q.clone()),
        _ => bail!("give exactly one of --to X,Y or --query TEXT"),
    };
    let map = load_map(&args.map, args.encoder)?;
    // The map folder alone is enough: bounds and floor from what its scan observed. The scene
    // (given, or the map's training source when it still loads) only scores the path against
    // the truth and feeds the baseline.
    let scene = match (&args.dataset, map.observed()) {
        (None, Some(_)) => map_scene(&map, None, args.name.as_deref()).ok(),
        _ => Some(map_scene(
            &map,
            args.dataset.as_deref(),
            args.name.as_deref(),
        )?),
    };
    let physics = match &scene {
        Some((_, s)) => Some(PhysicsScene::new(s, RobotConfig::default())?),
        None => None,
    };
    let (lo, hi, floor_z) = match (map.observed(), &physics) {
        (Some(o), _) => {
            let (lo, hi) = o.bounds();
            (lo, hi, o.floor_z)
        }
        (None, Some(p)) => {
            let (lo3, hi3) = p.bounds();
            (lo3.truncate(), hi3.truncate(), p.floor_z())
        }
        (None, None) => bail!(
            "{}: the map records no observed space (bounds, floor): give --dataset SCENE",
            args.map.display()
        ),
    };
    let t = Instant::now();
    let (name, result, grid) = match args.planner {
        PlannerKind::Baseline => {
            let Some((source, scene)) = &scene else {
                bail!("the baseline re-captures the scene: give --dataset SCENE");
            };
            let noise = match map.meta().noise {
                Some(n) => n,
                None => usanet::sensor::NoiseConfig::preset("realsense")?,
            };
            let grid = capture_baseline_grid(
                scene,
                source,
                &noise,
                &usanet::eval::HarnessConfig::default().occupancy,
            )?;
            let planner = BaselinePlanner::new(grid).with_snap(args.snap);
            let t = Instant::now();
            let r = planner.plan(args.from, &goal);
            eprintln!("planned in {:.3} s", t.elapsed().as_secs_f64());
            (planner.name(), r, planner.grid().clone())
        }
        PlannerKind::Grid => {
            let config = GridPlannerConfig {
                cell_m: args.cell,
                snap_m: args.snap,
                ..grid_config(args.grid_config.as_deref())?
            };
            let radius = config.robot_radius_m;
            let planner = GridPlanner::new(&map, lo, hi, floor_z, config)?;
            if let Some(file) = &args.evidence_png {
                let truth = match &scene {
                    Some((_, s)) => Some(usanet::sensor::free_space_grid(
                        &PhysicsScene::new(s, RobotConfig::cylinder(radius))?,
                        planner.traversability().grid().cell_m,
                        0.0,
                    )?),
                    None => None,
                };
                write_evidence_png(file, planner.traversability().evidence(), truth.as_ref())?;
            }
            let t = Instant::now();
            let r = planner.plan(args.from, &goal);
            eprintln!("planned in {:.3} s", t.elapsed().as_secs_f64());
            (planner.name(), r, planner.grid().clone())
        }
        PlannerKind::Gradient => {
            let config = GradientPlannerConfig {
                snap_m: args.snap,
                ..GradientPlannerConfig::default()
            };
            let planner = GradientPlanner::new(&map, lo, hi, floor_z, config)?;
            let t = Instant::now();
            let r = planner.plan(args.from, &goal);
            eprintln!("planned in {:.3} s", t.elapsed().as_secs_f64());
            (planner.name(), r, planner.initial_planner().grid().clone())
        }
    };
    let seconds = t.elapsed().as_secs_f64();
    if let Some(file) = &args.png {
        // The grid is drawn even when planning failed: it shows why.
        let free = grid.map(|_, &occupied| !occupied);
        let drawn = result
            .as_ref()
            .map(|p| p.waypoints.clone())
            .unwrap_or_default();
        write_paths_png(file, &free, std::slice::from_ref(&drawn))?;
    }
    let path = result.with_context(|| format!("the {name} planner"))?;
    let collision = match &physics {
        Some(p) => Some(p.first_collision_along(&path.as_arrays())?.is_some()),
        None => None,
    };
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "planner": name,
                "waypoints": path.as_arrays(),
                "goal": [path.goal.x, path.goal.y],
                "length_m": path.length_m(),
                "seconds": seconds,
                "collides_in_true_scene": collision,
            }))?
        );
    } else {
        println!(
            "{name}: {} waypoints, {:.2} m, goal ({:.2}, {:.2}){}",
            path.waypoints.len(),
            path.length_m(),
            path.goal.x,
            path.goal.y,
            match collision {
                Some(true) => " (collides in the true scene)",
                Some(false) => " (touches nothing in the true scene)",
                None => " (no scene to check it against)",
            }
        );
        for p in &path.waypoints {
            println!("{:.3},{:.3}", p.x, p.y);
        }
    }
    Ok(())
}
