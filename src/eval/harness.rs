//! [`run_harness`]: every planner on random start/goal pairs (Table I) and on text queries
//! (Table II), each path checked against the true scene.

use std::sync::Arc;
use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::grid::{Cell, Grid2, OccupancyGrid, distance_field};
use crate::math::{Vec2, Vec3};
use crate::physics::{FLOOR_COLLIDER_ID, PhysicsScene, RobotConfig, RobotPose};
use crate::plan::{
    BaselinePlanner, DifferentiableField, Goal, GradientPlanner, GradientPlannerConfig,
    GridPlanner, GridPlannerConfig, Planner, Traversability,
};
use crate::progress::Progress;
use crate::scene::{GroundTruth, Scene, SceneRoom};
use crate::sensor::free_space_grid;

use super::config::{HarnessConfig, resolve_queries};
use super::error::EvalError;
use super::metrics::{path_collisions, spl};
use super::plot::{PlotData, QueryPlot};
use super::queries::QueryGoal;
use super::report::{FirstContact, HarnessReport, PairRecord, PlanRecord, PlannerRow, QueryRecord};
use super::structured_queries::target_instances;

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
    /// What success is judged against.
    goal: QueryGoal,
    /// The target objects' instance ids (a room goal's: none).
    instance_ids: Vec<u32>,
    /// A room goal's rooms (success: stopping inside one); empty otherwise.
    rooms: Vec<SceneRoom>,
    /// The room kind of a room goal or of an instance goal in a room.
    room_kind: Option<String>,
    /// The target objects' exact distance (`None` for a room goal).
    truth: Option<GroundTruth>,
    /// Free cells of the geodesic grid from which the goal counts as reached.
    success_cells: Vec<Cell>,
}

/// One episode as SPL sees it: `(success, geodesic_m, path_m)`.
type Episode = (bool, f32, f32);

/// Runs every planner (baseline, grid at each cell size, gradient) on `config.pairs` random
/// start/goal pairs and on the queries, and scores them against the true scene.
///
/// # Errors
/// A bad config, a scene without free space or objects, a planner that cannot be built, or a
/// physics failure. Failed plans are counted in the report, not errors.
pub fn run_harness<F: DifferentiableField>(
    inputs: &HarnessInputs<'_, F>,
    config: &HarnessConfig,
    progress: &dyn Progress,
) -> Result<HarnessReport, EvalError> {
    config.validate()?;
    let space = TrueSpace::new(inputs, config)?;
    let planners = HarnessPlanners::build(inputs, config, &space)?;
    let queries = query_targets(
        inputs.scene,
        &inputs.scene_name,
        config,
        &space.geo,
        space.floor_z,
    )?;
    let scorer = Scorer {
        scene_name: &inputs.scene_name,
        scene: inputs.scene,
        map: inputs.map,
        config,
        space: &space,
        planners: planners.all(),
    };
    let names: Vec<String> = scorer.planners.iter().map(|p| p.name()).collect();
    // Every planner but the baseline understands text goals.
    let semantic: Vec<bool> = (0..names.len()).map(|i| i > 0).collect();

    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let total = config.pairs + queries.len() * config.starts_per_query;
    progress.begin(&format!("eval {}", inputs.scene_name), Some(total as u64));
    let pairs = scorer.random_pairs(&mut rng, progress)?;
    let query_records = scorer.query_runs(&queries, &mut rng, progress)?;
    progress.end();

    let rows = summarise(
        &names,
        &semantic,
        &planners.build_times_s,
        &pairs,
        &query_records,
    );
    let plot = plot_data(
        inputs,
        config,
        &queries,
        &space,
        &pairs,
        &query_records,
        planners.grids.first().map(|g| g.grid()),
    );
    let agreement = plot.free_space_agreement();
    Ok(HarnessReport {
        scene: inputs.scene_name.clone(),
        free_space_closed: agreement.map(|a| a.0),
        free_space_opened: agreement.map(|a| a.1),
        config: config.clone(),
        free_cells: space.candidates.len(),
        planners: rows,
        pairs,
        queries: query_records,
        plot,
    })
}

/// [`EvalError::Scene`] about `scene`.
fn scene_error(scene: &str, message: &str) -> EvalError {
    EvalError::Scene {
        scene: scene.to_string(),
        message: message.to_string(),
    }
}

/// The true scene as the harness scores against it: the robot's collision world and the
/// ground-truth free space.
struct TrueSpace {
    /// The scene with the robot as a cylinder of the grid planners' radius.
    physics: PhysicsScene,
    /// Height of the floor, metres.
    floor_z: f32,
    /// Lower corner of the floor rectangle, metres.
    lo: Vec2,
    /// Upper corner of the floor rectangle, metres.
    hi: Vec2,
    /// Where the robot fits (geodesics, success).
    geo: OccupancyGrid,
    /// Where it fits with `start_margin_m` to spare.
    roomy: OccupancyGrid,
    /// Cells free in both grids: where starts and goals are drawn.
    candidates: Vec<Cell>,
}

impl TrueSpace {
    /// The physics and free-space grids of `inputs.scene`.
    ///
    /// # Errors
    /// A physics failure, or fewer than two cells for starts and goals.
    fn new<F: DifferentiableField>(
        inputs: &HarnessInputs<'_, F>,
        config: &HarnessConfig,
    ) -> Result<Self, EvalError> {
        let radius = config.grid.robot_radius_m;
        let physics = PhysicsScene::new(inputs.scene, RobotConfig::cylinder(radius))?;
        let floor_z = physics.floor_z();
        let (lo3, hi3) = physics.bounds();
        let geo = free_space_grid(&physics, config.geodesic_cell_m, 0.0)?;
        let roomy = free_space_grid(&physics, config.geodesic_cell_m, config.start_margin_m)?;
        let candidates: Vec<Cell> = (0..roomy.data.len())
            .map(|i| roomy.cell_of_index(i))
            .filter(|&c| roomy.is_free(c) && geo.is_free(c))
            .collect();
        if candidates.len() < 2 {
            return Err(scene_error(
                &inputs.scene_name,
                "no free floor for the robot",
            ));
        }
        Ok(Self {
            physics,
            floor_z,
            lo: lo3.truncate(),
            hi: hi3.truncate(),
            geo,
            roomy,
            candidates,
        })
    }

    /// Length of the floor rectangle's diagonal, metres.
    fn diagonal_m(&self) -> f32 {
        (self.hi - self.lo).length()
    }

    /// The centre of a random candidate cell (one draw of `rng`).
    fn random_spot(&self, rng: &mut ChaCha8Rng) -> Vec2 {
        let k = rng.random_range(0..self.candidates.len());
        self.roomy.cell_center(self.candidates[k])
    }

    /// A start and a goal among the candidates at least `min_m` apart (straight line), in
    /// at most 10 000 tries.
    fn random_pair(&self, rng: &mut ChaCha8Rng, min_m: f32) -> Option<(Vec2, Vec2)> {
        for _ in 0..10_000 {
            let a = self.random_spot(rng);
            let b = self.random_spot(rng);
            if (b - a).length() > min_m {
                return Some((a, b));
            }
        }
        None
    }

    /// Geodesic distances (metres) over the free space from the cell of `start` (infinite
    /// everywhere when `start` is off the grid, and where it cannot reach).
    fn geodesics_from(&self, start: Vec2) -> Grid2<f32> {
        let sources: Vec<Cell> = self.geo.cell_at(start).into_iter().collect();
        distance_field(&self.geo, &sources)
    }
}

/// Whether a free cell of `free` that `geodesics` reaches lies within one cell of `end` (the
/// robot's centre may sit between cell centres).
fn reached_near(free: &OccupancyGrid, geodesics: &Grid2<f32>, end: Vec2) -> bool {
    free.cell_at(end).is_some_and(|(cx, cy)| {
        (cx.saturating_sub(1)..=cx + 1).any(|x| {
            (cy.saturating_sub(1)..=cy + 1).any(|y| {
                free.get((x, y)).is_some_and(|&blocked| !blocked)
                    && geodesics.data[free.index((x, y))].is_finite()
            })
        })
    })
}

/// The planners under test.
struct HarnessPlanners<'a, F: DifferentiableField> {
    /// On the point-cloud occupancy grid.
    baseline: BaselinePlanner,
    /// On the map, one per `config.grid_cells_m`.
    grids: Vec<GridPlanner<'a, F>>,
    /// On the map, when `config.with_gradient`.
    gradient: Option<GradientPlanner<'a, F>>,
    /// Seconds each took to build, in the order of [`Self::all`] (the baseline's grid is
    /// given: 0; the grid planners share one traversability grid, counted in each).
    build_times_s: Vec<f64>,
}

impl<'a, F: DifferentiableField> HarnessPlanners<'a, F> {
    /// Builds every planner over the floor rectangle of `space`.
    ///
    /// # Errors
    /// A planner that cannot be built.
    fn build(
        inputs: &HarnessInputs<'a, F>,
        config: &HarnessConfig,
        space: &TrueSpace,
    ) -> Result<Self, EvalError> {
        let baseline = BaselinePlanner::new(inputs.baseline_grid.clone()).with_snap(config.snap_m);
        let mut build_times_s = vec![0.0f64];
        let grids = grid_planners(inputs.map, config, space, &mut build_times_s)?;
        let gradient = if config.with_gradient {
            let t = Instant::now();
            let g = GradientPlanner::new(
                inputs.map,
                space.lo,
                space.hi,
                space.floor_z,
                GradientPlannerConfig {
                    snap_m: config.snap_m,
                    ..config.gradient.clone()
                },
            )?;
            build_times_s.push(t.elapsed().as_secs_f64());
            Some(g)
        } else {
            None
        };
        Ok(Self {
            baseline,
            grids,
            gradient,
            build_times_s,
        })
    }

    /// Every planner in report order: the baseline, the grid planners, the gradient planner.
    fn all(&self) -> Vec<&dyn Planner> {
        let mut planners: Vec<&dyn Planner> = vec![&self.baseline];
        for g in &self.grids {
            planners.push(g);
        }
        if let Some(g) = &self.gradient {
            planners.push(g);
        }
        planners
    }
}

/// One grid planner on `map` per cell size of `config.grid_cells_m`, all on one fine
/// traversability grid; pushes each one's build time onto `build_times_s`.
///
/// # Errors
/// A bad grid config or field.
fn grid_planners<'a, F: DifferentiableField>(
    map: &'a F,
    config: &HarnessConfig,
    space: &TrueSpace,
    build_times_s: &mut Vec<f64>,
) -> Result<Vec<GridPlanner<'a, F>>, EvalError> {
    let (lo, hi) = (space.lo, space.hi);
    // One fine traversability grid for every cell size (and one similarity per query).
    let t = Instant::now();
    let traversability = Arc::new(Traversability::new(
        map,
        lo,
        hi,
        space.floor_z,
        &config.grid.footprint(),
    )?);
    let shared_build_s = t.elapsed().as_secs_f64();
    let mut grids = Vec::with_capacity(config.grid_cells_m.len());
    for &cell in &config.grid_cells_m {
        let t = Instant::now();
        let grid_config = GridPlannerConfig {
            cell_m: cell,
            snap_m: config.snap_m,
            ..config.grid.clone()
        };
        grids.push(GridPlanner::with_traversability(
            map,
            traversability.clone(),
            lo,
            hi,
            grid_config,
        )?);
        build_times_s.push(shared_build_s + t.elapsed().as_secs_f64());
    }
    Ok(grids)
}

/// Plans with every planner and scores the paths against the true scene.
struct Scorer<'a, F: DifferentiableField> {
    /// For errors.
    scene_name: &'a str,
    /// The true scene: labels of what a path touches.
    scene: &'a Scene,
    /// The field whose similarity scores where a query's paths end.
    map: &'a F,
    config: &'a HarnessConfig,
    space: &'a TrueSpace,
    /// In report order.
    planners: Vec<&'a dyn Planner>,
}

impl<F: DifferentiableField> Scorer<'_, F> {
    /// Table I: `config.pairs` random start/goal pairs drawn with `rng`, one progress step
    /// each.
    ///
    /// # Errors
    /// No pair far enough apart, or a physics failure.
    fn random_pairs(
        &self,
        rng: &mut ChaCha8Rng,
        progress: &dyn Progress,
    ) -> Result<Vec<PairRecord>, EvalError> {
        let min_m = self.config.min_goal_fraction * self.space.diagonal_m();
        let mut pairs = Vec::with_capacity(self.config.pairs);
        for _ in 0..self.config.pairs {
            let (start, goal) = self.space.random_pair(rng, min_m).ok_or_else(|| {
                scene_error(self.scene_name, "no start/goal pair far enough apart")
            })?;
            pairs.push(self.pair_record(start, goal)?);
            progress.advance(1);
        }
        Ok(pairs)
    }

    /// Every planner from `start` to the point `goal`, with the true geodesic.
    fn pair_record(&self, start: Vec2, goal: Vec2) -> Result<PairRecord, EvalError> {
        let plans = self.plans(start, &Goal::Point(goal))?;
        let geodesics = self.space.geodesics_from(start);
        let geo = &self.space.geo;
        let geodesic_m = geo
            .cell_at(goal)
            .map(|c| geodesics.data[geo.index(c)])
            .filter(|d| d.is_finite());
        Ok(PairRecord {
            start: start.to_array(),
            goal: goal.to_array(),
            geodesic_m,
            plans,
        })
    }

    /// Table II: each query from `config.starts_per_query` random starts drawn with `rng`,
    /// one progress step each.
    ///
    /// # Errors
    /// A physics failure.
    fn query_runs(
        &self,
        queries: &[QueryTarget],
        rng: &mut ChaCha8Rng,
        progress: &dyn Progress,
    ) -> Result<Vec<QueryRecord>, EvalError> {
        let mut records = Vec::new();
        for q in queries {
            for _ in 0..self.config.starts_per_query {
                let start = self.space.random_spot(rng);
                records.push(self.query_record(q, start)?);
                progress.advance(1);
            }
        }
        Ok(records)
    }

    /// Every planner from `start` to the query `q`: the map's score where each path ends and
    /// whether it reached the goal.
    fn query_record(&self, q: &QueryTarget, start: Vec2) -> Result<QueryRecord, EvalError> {
        let plans = self.plans(start, &Goal::Query(q.text.clone()))?;
        let geodesics = self.space.geodesics_from(start);
        let geo = &self.space.geo;
        let geodesic_m = q
            .success_cells
            .iter()
            .map(|&c| geodesics.data[geo.index(c)])
            .fold(f32::INFINITY, f32::min);
        let mut scores = Vec::with_capacity(plans.len());
        let mut successes = Vec::with_capacity(plans.len());
        for p in &plans {
            let Some(end) = p.waypoints.last().copied() else {
                scores.push(None);
                successes.push(None);
                continue;
            };
            let points = self.points_above(end);
            scores.push(self.best_similarity(&points, &q.text));
            successes.push(Some(self.reached(q, end, &points, &geodesics)?));
        }
        Ok(QueryRecord {
            query: q.text.clone(),
            labels: q.labels.clone(),
            paraphrase: q.paraphrase,
            goal: q.goal,
            instance_ids: q.instance_ids.clone(),
            room: q.room_kind.clone(),
            start: start.to_array(),
            geodesic_m: geodesic_m.is_finite().then_some(geodesic_m),
            plans,
            scores,
            successes,
        })
    }

    /// Every planner's plan from `start` to `goal`, in report order.
    fn plans(&self, start: Vec2, goal: &Goal) -> Result<Vec<PlanRecord>, EvalError> {
        self.planners
            .iter()
            .map(|p| self.plan_record(*p, start, goal))
            .collect()
    }

    /// One plan, timed, with its collisions in the true scene (a failed plan is a record
    /// with its error, not an error).
    ///
    /// # Errors
    /// A physics failure while sweeping the path.
    fn plan_record(
        &self,
        planner: &dyn Planner,
        start: Vec2,
        goal: &Goal,
    ) -> Result<PlanRecord, EvalError> {
        let t = Instant::now();
        let result = planner.plan(start, goal);
        let seconds = t.elapsed().as_secs_f64();
        Ok(match result {
            Ok(path) => {
                let c = path_collisions(&self.space.physics, &path.waypoints, SWEEP_PIECE_M)?;
                PlanRecord {
                    waypoints: path.waypoints.clone(),
                    length_m: Some(path.length_m()),
                    collisions: c.collisions,
                    first_contact: c.first_contact_at.map(|at| FirstContact {
                        at,
                        label: c
                            .first_contact_instance
                            .map_or_else(String::new, |id| self.label_of(id)),
                    }),
                    error: None,
                    seconds,
                }
            }
            Err(e) => PlanRecord {
                waypoints: Vec::new(),
                length_m: None,
                collisions: 0,
                first_contact: None,
                error: Some(e.to_string()),
                seconds,
            },
        })
    }

    /// The label of instance `id` in the true scene (`floor` for the floor plane).
    fn label_of(&self, id: u32) -> String {
        if id == FLOOR_COLLIDER_ID {
            return "floor".into();
        }
        self.scene
            .objects
            .iter()
            .find(|o| o.instance_id == id)
            .map_or_else(|| format!("instance {id}"), |o| o.label.clone())
    }

    /// The points above `end` at the grid's sample heights over the floor.
    fn points_above(&self, end: Vec2) -> Vec<Vec3> {
        self.config
            .grid
            .sample_heights_m
            .iter()
            .map(|h| Vec3::new(end.x, end.y, self.space.floor_z + h))
            .collect()
    }

    /// The map's best similarity of `text` over `points` (`None` when it cannot score it).
    fn best_similarity(&self, points: &[Vec3], text: &str) -> Option<f32> {
        self.map
            .similarity(points, text)
            .ok()
            .map(|s| s.into_iter().fold(f32::NEG_INFINITY, f32::max))
    }

    /// Whether a path ending at `end` (sampled at `points`) reached `q`: within the success
    /// radius of its objects (inside one of a room goal's rooms), where the robot fits, and
    /// connected to the start (`geodesics`).
    ///
    /// # Errors
    /// A physics failure.
    fn reached(
        &self,
        q: &QueryTarget,
        end: Vec2,
        points: &[Vec3],
        geodesics: &Grid2<f32>,
    ) -> Result<bool, EvalError> {
        let near = match &q.truth {
            _ if !q.rooms.is_empty() => q.rooms.iter().any(|r| r.contains(end)),
            Some(truth) => {
                points
                    .iter()
                    .map(|p| truth.distance(*p).distance_m())
                    .fold(f32::INFINITY, f32::min)
                    <= self.config.success_radius_m
            }
            None => false,
        };
        let fits = !self
            .space
            .physics
            .collides_at(RobotPose::new(end.x, end.y, 0.0))?;
        let reachable = reached_near(&self.space.geo, geodesics, end);
        Ok(near && fits && reachable)
    }
}

/// The queries with their targets (see [`resolve_queries`]): the objects a query means (every
/// object of its labels, or one instance, [`target_instances`]) and the free cells within the
/// success radius of them; for a room goal, its rooms and the free cells inside them.
fn query_targets(
    scene: &Scene,
    scene_name: &str,
    config: &HarnessConfig,
    geo: &OccupancyGrid,
    floor_z: f32,
) -> Result<Vec<QueryTarget>, EvalError> {
    let mut out = Vec::new();
    for q in resolve_queries(scene, scene_name, config)? {
        let goal = q.goal();
        let ids = target_instances(scene, &q);
        if goal == QueryGoal::Room {
            let rooms: Vec<SceneRoom> = scene
                .rooms
                .iter()
                .filter(|r| Some(r.kind()) == q.room)
                .cloned()
                .collect();
            let success_cells = (0..geo.data.len())
                .map(|i| geo.cell_of_index(i))
                .filter(|&c| geo.is_free(c) && rooms.iter().any(|r| r.contains(geo.cell_center(c))))
                .collect();
            out.push(QueryTarget {
                text: q.text,
                labels: q.labels,
                paraphrase: false,
                goal,
                instance_ids: Vec::new(),
                rooms,
                room_kind: q.room,
                truth: None,
                success_cells,
            });
            continue;
        }
        let objects: Vec<_> = scene
            .objects
            .iter()
            .filter(|o| ids.contains(&o.instance_id) && o.triangle_count() > 0)
            .cloned()
            .collect();
        if objects.is_empty() {
            return Err(EvalError::Scene {
                scene: scene_name.to_string(),
                message: format!(
                    "query `{}`: no object of {:?} is its target (near {:?}, room {:?})",
                    q.text, q.labels, q.near, q.room
                ),
            });
        }
        let bounds = Scene::from_objects(objects.clone()).bounds();
        let truth =
            GroundTruth::new(&Scene::from_objects(objects)).map_err(|e| EvalError::Scene {
                scene: scene_name.to_string(),
                message: format!("query `{}`: {e}", q.text),
            })?;
        let success_cells = match bounds {
            Some(bounds) => success_cells(&truth, bounds, config, geo, floor_z),
            None => Vec::new(),
        };
        out.push(QueryTarget {
            text: q.text,
            labels: q.labels,
            paraphrase: q.paraphrase,
            goal,
            instance_ids: ids,
            rooms: Vec::new(),
            room_kind: q.room,
            truth: Some(truth),
            success_cells,
        });
    }
    Ok(out)
}

/// The free cells of `geo` within `config.success_radius_m` of `truth` (whose objects lie
/// within `bounds`) at any of the grid's sample heights above `floor_z`, in index order.
fn success_cells(
    truth: &GroundTruth,
    (lo, hi): (Vec3, Vec3),
    config: &HarnessConfig,
    geo: &OccupancyGrid,
    floor_z: f32,
) -> Vec<Cell> {
    let r = config.success_radius_m;
    let mut cells = Vec::new();
    for i in 0..geo.data.len() {
        let c = geo.cell_of_index(i);
        if !geo.is_free(c) {
            continue;
        }
        let p = geo.cell_center(c);
        if p.x < lo.x - r || p.x > hi.x + r || p.y < lo.y - r || p.y > hi.y + r {
            continue;
        }
        let near = config.grid.sample_heights_m.iter().any(|h| {
            truth
                .distance(Vec3::new(p.x, p.y, floor_z + h))
                .distance_m()
                <= r
        });
        if near {
            cells.push(c);
        }
    }
    cells
}

/// Per-planner aggregates.
fn summarise(
    names: &[String],
    semantic: &[bool],
    build_times: &[f64],
    pairs: &[PairRecord],
    queries: &[QueryRecord],
) -> Vec<PlannerRow> {
    (0..names.len())
        .map(|i| {
            let (ratios, failed_plans) = length_ratios(pairs, i);
            let q = QueryTally::of(queries, semantic, i);
            let p = PlanTally::of(pairs, queries, semantic[i], i);
            PlannerRow {
                name: names[i].clone(),
                length_ratio: mean(&ratios),
                semantic_ratio: mean(&q.semantic_ratios),
                failed_plans,
                failed_queries: q.failed,
                plans: p.plans,
                collision_rate: p.collision_rate,
                collisions_per_m: p.collisions_per_m,
                success: success_rate(&q.episodes),
                spl: spl(&q.episodes),
                label_success: success_rate(&q.label_episodes),
                label_spl: spl(&q.label_episodes),
                paraphrase_success: success_rate(&q.paraphrase_episodes),
                paraphrase_spl: spl(&q.paraphrase_episodes),
                instance_success: success_rate(&q.instance_episodes),
                instance_spl: spl(&q.instance_episodes),
                room_success: success_rate(&q.room_episodes),
                room_spl: spl(&q.room_episodes),
                plan_time_s: p.mean_time_s,
                max_plan_time_s: p.max_time_s,
                build_time_s: build_times.get(i).copied().unwrap_or(0.0),
            }
        })
        .collect()
}

/// The mean of `v`; `None` when empty.
fn mean(v: &[f64]) -> Option<f64> {
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// The fraction of successful episodes; `None` without episodes.
fn success_rate(episodes: &[Episode]) -> Option<f64> {
    (!episodes.is_empty())
        .then(|| episodes.iter().filter(|e| e.0).count() as f64 / episodes.len() as f64)
}

/// Table I of planner `i`: its path length over the shortest of the pair, on each pair it
/// solved (1 where the shortest is 0 m), and the number of pairs it failed.
fn length_ratios(pairs: &[PairRecord], i: usize) -> (Vec<f64>, usize) {
    let mut ratios = Vec::new();
    let mut failed = 0;
    for pair in pairs {
        let best = pair
            .plans
            .iter()
            .filter_map(|p| p.length_m)
            .fold(f32::INFINITY, f32::min);
        match pair.plans[i].length_m {
            Some(l) if best > 0.0 => ratios.push(f64::from(l / best)),
            Some(_) => ratios.push(1.0),
            None => failed += 1,
        }
    }
    (ratios, failed)
}

/// Table II of one planner (empty for a planner that takes no text goals).
#[derive(Default)]
struct QueryTally {
    /// Its score over the best semantic planner's, on each query it scored.
    semantic_ratios: Vec<f64>,
    /// Queries it found no path for.
    failed: usize,
    /// The queries with a finite geodesic.
    episodes: Vec<Episode>,
    /// Those of `episodes` whose text names a label.
    label_episodes: Vec<Episode>,
    /// Those of `episodes` whose text names none.
    paraphrase_episodes: Vec<Episode>,
    /// Those of `episodes` of instance goals (not among the label and paraphrase ones).
    instance_episodes: Vec<Episode>,
    /// Those of `episodes` of room goals (not among the label and paraphrase ones).
    room_episodes: Vec<Episode>,
}

impl QueryTally {
    /// The tally of planner `i` of `semantic`. Cosine similarities are mapped to [0, 1] by
    /// (1 + c) / 2 before the ratio (the paper's CLIP scores are positive; ours can be
    /// negative).
    fn of(queries: &[QueryRecord], semantic: &[bool], i: usize) -> Self {
        let mut tally = Self::default();
        if !semantic[i] {
            return tally;
        }
        for q in queries {
            let best = q
                .scores
                .iter()
                .zip(semantic)
                .filter(|(_, s)| **s)
                .filter_map(|(v, _)| *v)
                .fold(f32::NEG_INFINITY, f32::max);
            match q.scores[i] {
                Some(s) if best > -1.0 => tally
                    .semantic_ratios
                    .push(f64::from((1.0 + s) / (1.0 + best))),
                Some(_) => {}
                None => tally.failed += 1,
            }
            if let Some(l) = q.geodesic_m {
                let success = q.successes[i].unwrap_or(false);
                let p = q.plans[i].length_m.unwrap_or(f32::INFINITY);
                tally.episodes.push((success, l, p));
                match (q.goal, q.paraphrase) {
                    (QueryGoal::Instance, _) => tally.instance_episodes.push((success, l, p)),
                    (QueryGoal::Room, _) => tally.room_episodes.push((success, l, p)),
                    (QueryGoal::Category, true) => tally.paraphrase_episodes.push((success, l, p)),
                    (QueryGoal::Category, false) => tally.label_episodes.push((success, l, p)),
                }
            }
        }
        tally
    }
}

/// Collisions and times over every plan one planner made.
struct PlanTally {
    /// Plans asked for (pairs, and queries for a semantic planner).
    plans: usize,
    /// Fraction of the paths found that collide.
    collision_rate: f64,
    /// Collisions per metre of the paths found.
    collisions_per_m: f64,
    /// Mean planning time, seconds.
    mean_time_s: f64,
    /// Longest planning time, seconds.
    max_time_s: f64,
}

impl PlanTally {
    /// The tally of planner `i` (`semantic`: whether it ran the queries too).
    fn of(pairs: &[PairRecord], queries: &[QueryRecord], semantic: bool, i: usize) -> Self {
        let all: Vec<&PlanRecord> = pairs
            .iter()
            .map(|p| &p.plans[i])
            .chain(queries.iter().filter(|_| semantic).map(|q| &q.plans[i]))
            .collect();
        let made: Vec<&&PlanRecord> = all.iter().filter(|p| p.length_m.is_some()).collect();
        let colliding = made.iter().filter(|p| p.collisions > 0).count();
        let collisions: usize = made.iter().map(|p| p.collisions).sum();
        let metres: f32 = made.iter().filter_map(|p| p.length_m).sum();
        let times: Vec<f64> = all.iter().map(|p| p.seconds).collect();
        Self {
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
            mean_time_s: mean(&times).unwrap_or(0.0),
            max_time_s: times.iter().cloned().fold(0.0, f64::max),
        }
    }
}

/// Data of the pictures: the true free space, some pairs, and heat maps of some queries.
fn plot_data<F: DifferentiableField>(
    inputs: &HarnessInputs<'_, F>,
    config: &HarnessConfig,
    queries: &[QueryTarget],
    space: &TrueSpace,
    pairs: &[PairRecord],
    records: &[QueryRecord],
    map_grid: Option<&OccupancyGrid>,
) -> PlotData {
    let (lo, hi) = (space.lo, space.hi);
    let sample = |grid: &OccupancyGrid| {
        let mut free: Grid2<bool> = Grid2::covering(lo, hi, config.plot_cell_m, false);
        for i in 0..free.data.len() {
            let c = free.cell_center(free.cell_of_index(i));
            free.data[i] = grid.cell_at(c).is_some_and(|g| grid.is_free(g));
        }
        free
    };
    let free = sample(&space.geo);
    let map_free = map_grid.map(sample);
    let heights = &config.grid.sample_heights_m;
    let mid = heights.get(heights.len() / 2).copied().unwrap_or(0.65);
    let mut query_plots = Vec::new();
    for q in queries.iter().take(config.plotted_queries) {
        let mut heat: Grid2<f32> = Grid2::covering(lo, hi, config.plot_cell_m, f32::NAN);
        let points: Vec<Vec3> = (0..heat.data.len())
            .map(|i| {
                let c = heat.cell_center(heat.cell_of_index(i));
                Vec3::new(c.x, c.y, space.floor_z + mid)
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
            first_contact: None,
            error: None,
            seconds: 0.5,
        }
    }

    /// [`summarise`] of two semantic planners "A" and "B".
    fn summarise_two(pairs: &[PairRecord], queries: &[QueryRecord]) -> Vec<PlannerRow> {
        summarise(
            &["A".into(), "B".into()],
            &[true, true],
            &[0.0, 0.0],
            pairs,
            queries,
        )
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
            goal: QueryGoal::Category,
            instance_ids: Vec::new(),
            room: None,
            start: [0.0, 0.0],
            geodesic_m: Some(3.0),
            plans: vec![plan(Some(6.0), 0), plan(Some(2.0), 0)],
            scores: vec![Some(0.8), Some(0.4)],
            successes: vec![Some(true), Some(false)],
        }];
        let rows = summarise_two(&pairs, &queries);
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
            goal: QueryGoal::Category,
            instance_ids: Vec::new(),
            room: None,
            start: [0.0, 0.0],
            geodesic_m: Some(2.0),
            plans: vec![plan(None, 0), plan(Some(2.0), 0)],
            scores: vec![None, Some(0.9)],
            successes: vec![None, Some(true)],
        });
        let rows = summarise_two(&pairs, &queries);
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
        assert_eq!((a.instance_success, a.room_success), (None, None));

        // An instance goal A reaches and a room goal B reaches: counted apart, never as
        // label queries or paraphrases.
        queries.push(QueryRecord {
            query: "the lamp next to the bed".into(),
            labels: vec!["lamp".into()],
            paraphrase: false,
            goal: QueryGoal::Instance,
            instance_ids: vec![7],
            room: None,
            start: [0.0, 0.0],
            geodesic_m: Some(2.0),
            plans: vec![plan(Some(2.0), 0), plan(Some(2.0), 0)],
            scores: vec![Some(0.5), Some(0.5)],
            successes: vec![Some(true), Some(false)],
        });
        queries.push(QueryRecord {
            query: "go to the kitchen".into(),
            labels: Vec::new(),
            paraphrase: false,
            goal: QueryGoal::Room,
            instance_ids: Vec::new(),
            room: Some("kitchen".into()),
            start: [0.0, 0.0],
            geodesic_m: Some(1.0),
            plans: vec![plan(Some(1.0), 0), plan(Some(1.0), 0)],
            scores: vec![Some(0.5), Some(0.5)],
            successes: vec![Some(false), Some(true)],
        });
        let rows = summarise_two(&pairs, &queries);
        let (a, b) = (&rows[0], &rows[1]);
        assert_eq!((a.label_success, b.label_success), (Some(1.0), Some(0.0)));
        assert_eq!(
            (a.instance_success, b.instance_success),
            (Some(1.0), Some(0.0))
        );
        assert_eq!((a.room_success, b.room_success), (Some(0.0), Some(1.0)));
        assert_eq!((a.success, b.success), (Some(0.5), Some(0.5)));
    }

    #[test]
    fn a_path_end_counts_as_reached_next_to_a_reached_free_cell_only() {
        // 0.5 m cells over 0..2.5 x 0..0.5: free, free, blocked, free, free (true = blocked).
        let mut grid: OccupancyGrid = Grid2::covering(Vec2::ZERO, Vec2::new(2.5, 0.5), 0.5, false);
        assert_eq!((grid.width, grid.height), (5, 1));
        grid.data[2] = true;
        // Reached from cell 0: cells 0 and 1; cells 3 and 4 lie beyond the wall.
        let mut geodesics = grid.map(|_, _| f32::INFINITY);
        geodesics.data[0] = 0.0;
        geodesics.data[1] = 0.5;
        // A finite value on a blocked cell (no distance field makes one) must not count.
        geodesics.data[2] = 1.0;
        let at = |x: f32| reached_near(&grid, &geodesics, Vec2::new(x, 0.25));
        // On a reached cell, and on the blocked cell beside one.
        assert!(at(0.25) && at(0.75) && at(1.25));
        // Beside only the blocked cell and unreached ones, or off the grid.
        assert!(!at(1.75) && !at(2.25) && !at(-0.25) && !at(3.0));
    }
}
