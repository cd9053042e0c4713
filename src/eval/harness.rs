//! [`run_harness`]: every planner on random start/goal pairs (Table I) and on text queries
//! (Table II), each path checked against the true scene.

use std::sync::Arc;
use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::grid::{Cell, Grid2, OccupancyGrid, distance_field};
use crate::math::{Vec2, Vec3};
use crate::physics::{PhysicsScene, RobotConfig, RobotPose};
use crate::plan::{
    BaselinePlanner, DifferentiableField, Goal, GradientPlanner, GridPlanner, GridPlannerConfig,
    Planner, Traversability,
};
use crate::scene::{GroundTruth, Scene};
use crate::sensor::free_space_grid;

use super::config::HarnessConfig;
use super::error::EvalError;
use super::metrics::{path_collisions, spl};
use super::plot::{PlotData, QueryPlot};
use super::queries::resolve_queries;
use super::report::{HarnessReport, PairRecord, PlanRecord, PlannerRow, QueryRecord};

/// Length of the pieces paths are swept in, metres.
const SWEEP_PIECE_M: f32 = 0.1;

/// What the harness evaluates.
pub struct HarnessInputs<'a, F: DifferentiableField> {
    /// A name for the report ("apartment_1").
    pub scene_name: String,
    /// The true scene: ground truth for collisions, success and geodesics.
    pub scene: &'a Scene,
    /// The trained map (or any differentiable field) the grid and gradient planners use.
    pub map: &'a F,
    /// The baseline's point-cloud occupancy grid (see [`super::baseline_grid`]).
    pub baseline_grid: &'a OccupancyGrid,
}

/// One text goal with its ground truth.
struct QueryTarget {
    text: String,
    labels: Vec<String>,
    /// Whether the text names none of `labels`.
    paraphrase: bool,
    truth: GroundTruth,
    /// Free cells of the geodesic grid from which the goal counts as reached.
    success_cells: Vec<Cell>,
}

/// Runs every planner (baseline, grid at each cell size, gradient) on `config.pairs` random
/// start/goal pairs and on the queries, and scores them against the true scene.
///
/// # Errors
/// A bad config, a scene without free space or objects, a planner that cannot be built, or a
/// physics failure. Failed plans are counted in the report, not errors.
pub fn run_harness<F: DifferentiableField>(
    inputs: &HarnessInputs<'_, F>,
    config: &HarnessConfig,
    progress: &dyn crate::progress::Progress,
) -> Result<HarnessReport, EvalError> {
    config.validate()?;
    let scene_error = |message: String| EvalError::Scene {
        scene: inputs.scene_name.clone(),
        message,
    };
    let radius = config.grid.robot_radius_m;
    let physics = PhysicsScene::new(inputs.scene, RobotConfig::cylinder(radius))?;
    let floor_z = physics.floor_z();
    let (lo3, hi3) = physics.bounds();
    let (lo, hi) = (lo3.truncate(), hi3.truncate());
    let diagonal = (hi - lo).length();

    // Ground truth free space: where the robot fits (geodesics, success), and where it fits
    // with `start_margin_m` to spare (starts and goals).
    let geo = free_space_grid(&physics, config.geodesic_cell_m, 0.0)?;
    let roomy = free_space_grid(&physics, config.geodesic_cell_m, config.start_margin_m)?;
    let candidates: Vec<Cell> = (0..roomy.data.len())
        .map(|i| roomy.cell_of_index(i))
        .filter(|&c| roomy.is_free(c) && geo.is_free(c))
        .collect();
    if candidates.len() < 2 {
        return Err(scene_error("no free floor for the robot".into()));
    }

    // Planners.
    let baseline = BaselinePlanner::new(inputs.baseline_grid.clone()).with_snap(config.snap_m);
    let mut build_times = vec![0.0f64];
    let mut grids = Vec::new();
    // One fine traversability grid for every cell size (and one similarity per query).
    let t = Instant::now();
    let traversability = Arc::new(Traversability::new(
        inputs.map,
        lo,
        hi,
        floor_z,
        &config.grid,
    )?);
    let shared_build_s = t.elapsed().as_secs_f64();
    for &cell in &config.grid_cells_m {
        let t = Instant::now();
        let grid_config = GridPlannerConfig {
            cell_m: cell,
            snap_m: config.snap_m,
            ..config.grid.clone()
        };
        grids.push(GridPlanner::with_traversability(
            inputs.map,
            traversability.clone(),
            lo,
            hi,
            grid_config,
        )?);
        build_times.push(shared_build_s + t.elapsed().as_secs_f64());
    }
    let gradient = if config.with_gradient {
        let t = Instant::now();
        let g = GradientPlanner::new(
            inputs.map,
            lo,
            hi,
            floor_z,
            crate::plan::GradientPlannerConfig {
                snap_m: config.snap_m,
                ..config.gradient.clone()
            },
        )?;
        build_times.push(t.elapsed().as_secs_f64());
        Some(g)
    } else {
        None
    };
    let mut planners: Vec<&dyn Planner> = vec![&baseline];
    for g in &grids {
        planners.push(g);
    }
    if let Some(g) = &gradient {
        planners.push(g);
    }
    let names: Vec<String> = planners.iter().map(|p| p.name()).collect();
    let semantic: Vec<bool> = (0..planners.len()).map(|i| i > 0).collect();

    // Queries and their ground truth.
    let queries = query_targets(inputs.scene, &inputs.scene_name, config, &geo, floor_z)?;

    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let total = config.pairs + queries.len() * config.starts_per_query;
    let bar = progress;
    bar.begin(&format!("eval {}", inputs.scene_name), Some(total as u64));

    let run = |planner: &dyn Planner, start: Vec2, goal: &Goal| -> Result<PlanRecord, EvalError> {
        let t = Instant::now();
        let result = planner.plan(start, goal);
        let seconds = t.elapsed().as_secs_f64();
        Ok(match result {
            Ok(path) => {
                let c = path_collisions(&physics, &path.waypoints, SWEEP_PIECE_M)?;
                PlanRecord {
                    waypoints: path.waypoints.clone(),
                    length_m: Some(path.length_m()),
                    collisions: c.collisions,
                    error: None,
                    seconds,
                }
            }
            Err(e) => PlanRecord {
                waypoints: Vec::new(),
                length_m: None,
                collisions: 0,
                error: Some(e.to_string()),
                seconds,
            },
        })
    };

    // Table I: random pairs.
    let mut pairs = Vec::with_capacity(config.pairs);
    for _ in 0..config.pairs {
        let (start, goal) = draw_pair(
            &mut rng,
            &roomy,
            &candidates,
            config.min_goal_fraction * diagonal,
        )
        .ok_or_else(|| scene_error("no start/goal pair far enough apart".into()))?;
        let plans = planners
            .iter()
            .map(|p| run(*p, start, &Goal::Point(goal)))
            .collect::<Result<Vec<_>, _>>()?;
        let field = distance_field(&geo, &geo.cell_at(start).into_iter().collect::<Vec<_>>());
        let geodesic_m = geo
            .cell_at(goal)
            .map(|c| field.data[geo.index(c)])
            .filter(|d| d.is_finite());
        pairs.push(PairRecord {
            start: start.to_array(),
            goal: goal.to_array(),
            geodesic_m,
            plans,
        });
        bar.advance(1);
    }

    // Table II: queries from random starts.
    let mut query_records = Vec::new();
    for q in &queries {
        for _ in 0..config.starts_per_query {
            let start = roomy.cell_center(candidates[rng.random_range(0..candidates.len())]);
            let goal = Goal::Query(q.text.clone());
            let plans = planners
                .iter()
                .map(|p| run(*p, start, &goal))
                .collect::<Result<Vec<_>, _>>()?;
            let field = distance_field(&geo, &geo.cell_at(start).into_iter().collect::<Vec<_>>());
            let geodesic_m = q
                .success_cells
                .iter()
                .map(|&c| field.data[geo.index(c)])
                .fold(f32::INFINITY, f32::min);
            let mut scores = Vec::with_capacity(plans.len());
            let mut successes = Vec::with_capacity(plans.len());
            for p in &plans {
                let Some(end) = p.waypoints.last().copied() else {
                    scores.push(None);
                    successes.push(None);
                    continue;
                };
                let heights = &config.grid.sample_heights_m;
                let points: Vec<Vec3> = heights
                    .iter()
                    .map(|h| Vec3::new(end.x, end.y, floor_z + h))
                    .collect();
                let score = inputs
                    .map
                    .similarity(&points, &q.text)
                    .ok()
                    .map(|s| s.into_iter().fold(f32::NEG_INFINITY, f32::max));
                scores.push(score);
                let near = points
                    .iter()
                    .map(|p| q.truth.distance(*p).distance_m())
                    .fold(f32::INFINITY, f32::min)
                    <= config.success_radius_m;
                let fits = !physics.collides_at(RobotPose::new(end.x, end.y, 0.0))?;
                // Reachable: a free cell of the geodesic grid reached from the start lies
                // within one cell (the robot's centre may sit between cell centres).
                let reachable = geo.cell_at(end).is_some_and(|(cx, cy)| {
                    (cx.saturating_sub(1)..=cx + 1).any(|x| {
                        (cy.saturating_sub(1)..=cy + 1).any(|y| {
                            geo.get((x, y)).is_some_and(|&blocked| !blocked)
                                && field.data[geo.index((x, y))].is_finite()
                        })
                    })
                });
                successes.push(Some(near && fits && reachable));
            }
            query_records.push(QueryRecord {
                query: q.text.clone(),
                labels: q.labels.clone(),
                paraphrase: q.paraphrase,
                start: start.to_array(),
                geodesic_m: geodesic_m.is_finite().then_some(geodesic_m),
                plans,
                scores,
                successes,
            });
            bar.advance(1);
        }
    }
    bar.end();

    let rows = summarise(&names, &semantic, &build_times, &pairs, &query_records);
    let plot = plot_data(
        inputs,
        config,
        &queries,
        &geo,
        lo,
        hi,
        floor_z,
        &pairs,
        &query_records,
        grids.first().map(|g| g.grid()),
    );
    let agreement = plot.free_space_agreement();
    Ok(HarnessReport {
        scene: inputs.scene_name.clone(),
        free_space_closed: agreement.map(|a| a.0),
        free_space_opened: agreement.map(|a| a.1),
        config: config.clone(),
        free_cells: candidates.len(),
        planners: rows,
        pairs,
        queries: query_records,
        plot,
    })
}

/// A start and a goal among `candidates` at least `min_m` apart (straight line).
fn draw_pair(
    rng: &mut ChaCha8Rng,
    grid: &OccupancyGrid,
    candidates: &[Cell],
    min_m: f32,
) -> Option<(Vec2, Vec2)> {
    for _ in 0..10_000 {
        let a = grid.cell_center(candidates[rng.random_range(0..candidates.len())]);
        let b = grid.cell_center(candidates[rng.random_range(0..candidates.len())]);
        if (b - a).length() > min_m {
            return Some((a, b));
        }
    }
    None
}

/// The queries with their targets (see [`resolve_queries`]): the objects with the query's
/// labels, and the free cells within the success radius of them.
fn query_targets(
    scene: &Scene,
    scene_name: &str,
    config: &HarnessConfig,
    geo: &OccupancyGrid,
    floor_z: f32,
) -> Result<Vec<QueryTarget>, EvalError> {
    let mut out = Vec::new();
    for q in resolve_queries(scene, scene_name, config)? {
        let matched = q.labels;
        let objects: Vec<_> = scene
            .objects
            .iter()
            .filter(|o| matched.contains(&o.label) && o.triangle_count() > 0)
            .cloned()
            .collect();
        let bounds = Scene::from_objects(objects.clone()).bounds();
        let truth =
            GroundTruth::new(&Scene::from_objects(objects)).map_err(|e| EvalError::Scene {
                scene: scene_name.to_string(),
                message: format!("query `{}`: {e}", q.text),
            })?;
        let mut success_cells = Vec::new();
        if let Some((blo, bhi)) = bounds {
            let r = config.success_radius_m;
            for i in 0..geo.data.len() {
                let c = geo.cell_of_index(i);
                if !geo.is_free(c) {
                    continue;
                }
                let p = geo.cell_center(c);
                if p.x < blo.x - r || p.x > bhi.x + r || p.y < blo.y - r || p.y > bhi.y + r {
                    continue;
                }
                let near = config.grid.sample_heights_m.iter().any(|h| {
                    truth
                        .distance(Vec3::new(p.x, p.y, floor_z + h))
                        .distance_m()
                        <= r
                });
                if near {
                    success_cells.push(c);
                }
            }
        }
        out.push(QueryTarget {
            text: q.text,
            labels: matched,
            paraphrase: q.paraphrase,
            truth,
            success_cells,
        });
    }
    Ok(out)
}

/// Per-planner aggregates.
fn summarise(
    names: &[String],
    semantic: &[bool],
    build_times: &[f64],
    pairs: &[PairRecord],
    queries: &[QueryRecord],
) -> Vec<PlannerRow> {
    let n = names.len();
    let mut rows = Vec::with_capacity(n);
    for i in 0..n {
        // Table I: length over the best planner of the pair, over the pairs this one solved.
        let mut ratios = Vec::new();
        let mut failed_plans = 0;
        for pair in pairs {
            let best = pair
                .plans
                .iter()
                .filter_map(|p| p.length_m)
                .fold(f32::INFINITY, f32::min);
            match pair.plans[i].length_m {
                Some(l) if best > 0.0 => ratios.push(f64::from(l / best)),
                Some(_) => ratios.push(1.0),
                None => failed_plans += 1,
            }
        }
        // Table II: score over the best semantic planner's, cosine similarities mapped to
        // [0, 1] by (1 + c) / 2 first (the paper's CLIP scores are positive; ours can be
        // negative).
        let mut sem = Vec::new();
        let mut failed_queries = 0;
        let mut episodes = Vec::new();
        let mut label_episodes = Vec::new();
        let mut paraphrase_episodes = Vec::new();
        for q in queries {
            if !semantic[i] {
                continue;
            }
            let best = q
                .scores
                .iter()
                .zip(semantic)
                .filter(|(_, s)| **s)
                .filter_map(|(v, _)| *v)
                .fold(f32::NEG_INFINITY, f32::max);
            match q.scores[i] {
                Some(s) if best > -1.0 => sem.push(f64::from((1.0 + s) / (1.0 + best))),
                Some(_) => {}
                None => failed_queries += 1,
            }
            if let Some(l) = q.geodesic_m {
                let success = q.successes[i].unwrap_or(false);
                let p = q.plans[i].length_m.unwrap_or(f32::INFINITY);
                episodes.push((success, l, p));
                if q.paraphrase {
                    paraphrase_episodes.push((success, l, p));
                } else {
                    label_episodes.push((success, l, p));
                }
            }
        }
        // Collisions and times over every plan this planner made.
        let all: Vec<&PlanRecord> = pairs
            .iter()
            .map(|p| &p.plans[i])
            .chain(queries.iter().filter(|_| semantic[i]).map(|q| &q.plans[i]))
            .collect();
        let made: Vec<&&PlanRecord> = all.iter().filter(|p| p.length_m.is_some()).collect();
        let colliding = made.iter().filter(|p| p.collisions > 0).count();
        let collisions: usize = made.iter().map(|p| p.collisions).sum();
        let metres: f32 = made.iter().filter_map(|p| p.length_m).sum();
        let mean = |v: &[f64]| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
        let times: Vec<f64> = all.iter().map(|p| p.seconds).collect();
        let success_rate = |e: &[(bool, f32, f32)]| {
            (!e.is_empty()).then(|| e.iter().filter(|e| e.0).count() as f64 / e.len() as f64)
        };
        rows.push(PlannerRow {
            name: names[i].clone(),
            length_ratio: mean(&ratios),
            semantic_ratio: mean(&sem),
            failed_plans,
            failed_queries,
            plans: all.len(),
            collision_rate: if made.is_empty() {
                0.0
            } else {
                colliding as f64 / made.len() as f64
            },
            collisions_per_m: if metres > 0.0 {
                collisions as f64 / f64::from(metres)
            } else {
                0.0
            },
            success: success_rate(&episodes),
            spl: spl(&episodes),
            label_success: success_rate(&label_episodes),
            label_spl: spl(&label_episodes),
            paraphrase_success: success_rate(&paraphrase_episodes),
            paraphrase_spl: spl(&paraphrase_episodes),
            plan_time_s: mean(&times).unwrap_or(0.0),
            max_plan_time_s: times.iter().cloned().fold(0.0, f64::max),
            build_time_s: build_times.get(i).copied().unwrap_or(0.0),
        });
    }
    rows
}

/// Data of the pictures: the true free space, some pairs, and heat maps of some queries.
#[allow(clippy::too_many_arguments)]
fn plot_data<F: DifferentiableField>(
    inputs: &HarnessInputs<'_, F>,
    config: &HarnessConfig,
    queries: &[QueryTarget],
    geo: &OccupancyGrid,
    lo: Vec2,
    hi: Vec2,
    floor_z: f32,
    pairs: &[PairRecord],
    records: &[QueryRecord],
    map_grid: Option<&OccupancyGrid>,
) -> PlotData {
    let sample = |grid: &OccupancyGrid| {
        let mut free: Grid2<bool> = Grid2::covering(lo, hi, config.plot_cell_m, false);
        for i in 0..free.data.len() {
            let c = free.cell_center(free.cell_of_index(i));
            free.data[i] = grid.cell_at(c).is_some_and(|g| grid.is_free(g));
        }
        free
    };
    let free = sample(geo);
    let map_free = map_grid.map(sample);
    let heights = &config.grid.sample_heights_m;
    let mid = heights.get(heights.len() / 2).copied().unwrap_or(0.65);
    let mut query_plots = Vec::new();
    for q in queries.iter().take(config.plotted_queries) {
        let mut heat: Grid2<f32> = Grid2::covering(lo, hi, config.plot_cell_m, f32::NAN);
        let points: Vec<Vec3> = (0..heat.data.len())
            .map(|i| {
                let c = heat.cell_center(heat.cell_of_index(i));
                Vec3::new(c.x, c.y, floor_z + mid)
            })
            .collect();
        if let Ok(s) = inputs.map.similarity(&points, &q.text) {
            heat.data = s;
        }
        let paths = records
            .iter()
            .filter(|r| r.query == q.text)
            .map(|r| r.plans.iter().map(|p| p.waypoints.clone()).collect())
            .collect();
        query_plots.push(QueryPlot {
            query: q.text.clone(),
            heat,
            paths,
        });
    }
    let pair_paths = pairs
        .iter()
        .take(config.plotted_pairs)
        .map(|p| p.plans.iter().map(|r| r.waypoints.clone()).collect())
        .collect();
    PlotData {
        free,
        pair_paths,
        query_plots,
        map_free,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(length: Option<f32>, collisions: usize) -> PlanRecord {
        PlanRecord {
            waypoints: Vec::new(),
            length_m: length,
            collisions,
            error: None,
            seconds: 0.5,
        }
    }

    #[test]
    fn ratios_on_a_tiny_hand_computed_case() {
        // Pair 1: A 2 m, B 3 m. Pair 2: A 4 m, B failed. Pair 3: A 5 m, B 4 m (1 collision).
        let pairs = vec![
            PairRecord {
                start: [0.0, 0.0],
                goal: [1.0, 0.0],
                geodesic_m: Some(2.0),
                plans: vec![plan(Some(2.0), 0), plan(Some(3.0), 0)],
            },
            PairRecord {
                start: [0.0, 0.0],
                goal: [1.0, 0.0],
                geodesic_m: Some(4.0),
                plans: vec![plan(Some(4.0), 0), plan(None, 0)],
            },
            PairRecord {
                start: [0.0, 0.0],
                goal: [1.0, 0.0],
                geodesic_m: Some(4.0),
                plans: vec![plan(Some(5.0), 0), plan(Some(4.0), 1)],
            },
        ];
        // One query: scores A 0.8, B 0.4; A succeeds with a 6 m path on a 3 m geodesic.
        let mut queries = vec![QueryRecord {
            query: "the sofa".into(),
            labels: vec!["sofa".into()],
            paraphrase: false,
            start: [0.0, 0.0],
            geodesic_m: Some(3.0),
            plans: vec![plan(Some(6.0), 0), plan(Some(2.0), 0)],
            scores: vec![Some(0.8), Some(0.4)],
            successes: vec![Some(true), Some(false)],
        }];
        let rows = summarise(
            &["A".into(), "B".into()],
            &[true, true],
            &[0.0, 0.0],
            &pairs,
            &queries,
        );
        let (a, b) = (&rows[0], &rows[1]);
        assert!((a.length_ratio.unwrap() - (1.0 + 1.0 + 1.25) / 3.0).abs() < 1e-6);
        assert!((b.length_ratio.unwrap() - (1.5 + 1.0) / 2.0).abs() < 1e-6);
        assert_eq!((a.failed_plans, b.failed_plans), (0, 1));
        assert_eq!(a.semantic_ratio, Some(1.0));
        assert!((b.semantic_ratio.unwrap() - 1.4 / 1.8).abs() < 1e-6);
        assert_eq!((a.success, b.success), (Some(1.0), Some(0.0)));
        assert!((a.spl.unwrap() - 0.5).abs() < 1e-6);
        // B: 3 of 4 plans made, one of them collides; 1 collision over 3 + 4 + 2 m.
        assert!((b.collision_rate - 1.0 / 3.0).abs() < 1e-9);
        assert!((b.collisions_per_m - 1.0 / 9.0).abs() < 1e-6);
        assert_eq!(a.collision_rate, 0.0);
        assert_eq!(a.plans, 4);
        assert!((a.plan_time_s - 0.5).abs() < 1e-9);
        // Only a label query: the paraphrase split is empty.
        assert_eq!((a.label_success, a.label_spl), (a.success, a.spl));
        assert_eq!((a.paraphrase_success, a.paraphrase_spl), (None, None));

        // A paraphrase that A misses and B reaches on a 2 m path along a 2 m geodesic.
        queries.push(QueryRecord {
            query: "somewhere to sit".into(),
            labels: vec!["sofa".into()],
            paraphrase: true,
            start: [0.0, 0.0],
            geodesic_m: Some(2.0),
            plans: vec![plan(None, 0), plan(Some(2.0), 0)],
            scores: vec![None, Some(0.9)],
            successes: vec![None, Some(true)],
        });
        let rows = summarise(
            &["A".into(), "B".into()],
            &[true, true],
            &[0.0, 0.0],
            &pairs,
            &queries,
        );
        let (a, b) = (&rows[0], &rows[1]);
        assert_eq!((a.success, b.success), (Some(0.5), Some(0.5)));
        assert_eq!((a.label_success, b.label_success), (Some(1.0), Some(0.0)));
        assert_eq!(
            (a.paraphrase_success, b.paraphrase_success),
            (Some(0.0), Some(1.0))
        );
        assert!((a.label_spl.unwrap() - 0.5).abs() < 1e-6);
        assert_eq!((a.paraphrase_spl, b.paraphrase_spl), (Some(0.0), Some(1.0)));
        assert!((a.spl.unwrap() - 0.25).abs() < 1e-6);
    }
}
