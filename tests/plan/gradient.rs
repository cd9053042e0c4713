//! The gradient planner on the exact field of a box scene, checked with rapier.

use usanet::eval::path_collisions;
use usanet::grid::segment_is_free;
use usanet::math::{Vec2, Vec3};
use usanet::physics::PhysicsScene;
use usanet::plan::{
    Goal, GradientPlanner, GradientPlannerConfig, GridPlanner, GridPlannerConfig, GroundTruthField,
    PlanError, PlannedPath, Planner, SceneField,
};

use super::setup;

fn planner_with(
    field: &GroundTruthField,
    config: GradientPlannerConfig,
) -> GradientPlanner<'_, GroundTruthField> {
    GradientPlanner::new(
        field,
        Vec2::new(-0.1, -0.1),
        Vec2::new(8.1, 4.1),
        0.0,
        config,
    )
    .unwrap()
}

fn planner(field: &GroundTruthField) -> GradientPlanner<'_, GroundTruthField> {
    planner_with(
        field,
        GradientPlannerConfig {
            max_steps: 300,
            ..GradientPlannerConfig::default()
        },
    )
}

/// The 10 cm grid planner with smoothing on the same rectangle (the same grid as the
/// gradient planner's initial one).
fn smoothed_grid(field: &GroundTruthField) -> GridPlanner<'_, GroundTruthField> {
    GridPlanner::new(
        field,
        Vec2::new(-0.1, -0.1),
        Vec2::new(8.1, 4.1),
        0.0,
        GridPlannerConfig::default(),
    )
    .unwrap()
}

/// Every segment of `path` crosses only free cells of the planner's fine traversability grid
/// (what its segments are checked on), and rapier's swept robot touches nothing along it.
fn assert_feasible(
    planner: &GradientPlanner<'_, GroundTruthField>,
    physics: &PhysicsScene,
    path: &PlannedPath,
    what: &str,
) {
    assert_feasible_on(planner, physics, path, what, false);
}

/// [`assert_feasible`]; with `squeezed` (the grid path it started from goes where the full
/// buffer does not fit), on the narrow grid's free cells instead.
fn assert_feasible_on(
    planner: &GradientPlanner<'_, GroundTruthField>,
    physics: &PhysicsScene,
    path: &PlannedPath,
    what: &str,
    squeezed: bool,
) {
    let fine = planner.initial_planner().traversability();
    let grid = match (squeezed, fine.narrow_grid()) {
        (true, Some(narrow)) => narrow,
        _ => fine.grid(),
    };
    for (i, w) in path.waypoints.windows(2).enumerate() {
        assert!(
            segment_is_free(grid, w[0], w[1]),
            "{what}: segment {i} {:?} -> {:?} crosses an occupied cell",
            w[0],
            w[1]
        );
    }
    let c = path_collisions(physics, &path.waypoints, 0.05).unwrap();
    assert_eq!(c.collisions, 0, "{what}: rapier collisions {c:?}");
    let hit = physics.first_collision_along(&path.as_arrays()).unwrap();
    assert!(hit.is_none(), "{what}: {hit:?}");
}

#[test]
fn gradient_planner_shortens_the_grid_path_keeps_the_ends_and_never_collides() {
    let (_, field, physics) = setup();
    let planner = planner(&field);
    let start = Vec2::new(1.0, 1.0);
    let goal = Vec2::new(7.0, 3.3);
    let plan = planner.plan_with_trace(start, &Goal::Point(goal)).unwrap();
    // The start never moves; a point goal stays put too.
    assert_eq!(plan.path.waypoints.first(), Some(&start));
    assert_eq!(plan.path.waypoints.last(), Some(&goal));
    // Shortcut by line of sight: no more waypoints than the initial path.
    assert!(plan.path.waypoints.len() <= plan.initial.waypoints.len());
    // The initial path is the grid path thinned to segments of at most `waypoint_spacing_m`
    // (0.3 m) on free cells: at most half its cells (10-14 cm apart), every segment still
    // free.
    let spacing = planner.config().waypoint_spacing_m;
    let cells = planner
        .initial_planner()
        .plan(start, &Goal::Point(goal))
        .unwrap();
    assert!(
        2 * plan.initial.waypoints.len() <= cells.waypoints.len() + 2,
        "{} waypoints of {} cells",
        plan.initial.waypoints.len(),
        cells.waypoints.len()
    );
    let fine = planner.initial_planner().traversability().grid();
    for w in plan.initial.waypoints.windows(2) {
        assert!((w[1] - w[0]).length() <= spacing + 1e-5, "{w:?}");
        assert!(segment_is_free(fine, w[0], w[1]), "{w:?}");
    }
    // The loss goes down, mostly by the length.
    // The loss goes down; the straight line start-goal passes the door with clearance (y = 2.15
    // at x = 4, door free for y in [1.83, 2.17]), so the optimum is close to it.
    let first = plan.losses.first().unwrap().total;
    let last = plan.losses.last().unwrap().total;
    assert!(last < first - 5.0, "loss {first} -> {last}");
    let straight = (goal - start).length();
    assert!(plan.initial.length_m() > straight * 1.05);
    assert!(
        plan.path.length_m() < straight * 1.02,
        "{} vs straight {straight} (initial {})",
        plan.path.length_m(),
        plan.initial.length_m()
    );
    // Exact geometry: every waypoint keeps the robot radius from all surfaces at every height.
    for p in &plan.path.waypoints {
        for h in &planner.config().sample_heights_m {
            let d = field.sdf(&[Vec3::new(p.x, p.y, *h)]).unwrap()[0];
            assert!(d >= 0.28, "waypoint {p:?} at {h} m is {d} m from a surface");
        }
    }
    // rapier: the swept robot never touches anything.
    let hit = physics
        .first_collision_along(&plan.path.as_arrays())
        .unwrap();
    assert!(hit.is_none(), "gradient path collides: {hit:?}");
    // Lower bound: never shorter than the straight line.
    assert!(plan.path.length_m() >= straight);
}

#[test]
fn gradient_planner_moves_a_query_goal_towards_the_object() {
    let (_, field, physics) = setup();
    let start = Vec2::new(1.0, 1.0);
    // By default a text goal keeps the grid planner's end; only the interior moves.
    let fixed = planner(&field)
        .plan_with_trace(start, &Goal::Query("the table".into()))
        .unwrap();
    assert_eq!(
        fixed.path.waypoints.last(),
        fixed.initial.waypoints.last(),
        "the default keeps the grid planner's goal"
    );
    assert_feasible(&planner(&field), &physics, &fixed.path, "query, fixed end");
    // With `query_goal_moves` the paper's L_s pulls it towards the object.
    let planner = planner_with(
        &field,
        GradientPlannerConfig {
            query_goal_moves: true,
            ..GradientPlannerConfig::default()
        },
    );
    let plan = planner
        .plan_with_trace(start, &Goal::Query("the table".into()))
        .unwrap();
    assert_eq!(plan.path.waypoints.first(), Some(&start));
    let score = |p: Vec2| {
        field
            .similarity(&[Vec3::new(p.x, p.y, 0.35)], "the table")
            .unwrap()[0]
    };
    let before = score(*plan.initial.waypoints.last().unwrap());
    let after = score(*plan.path.waypoints.last().unwrap());
    // The table is 1 m x 1 m at (6, 2); the final waypoint ends within 1 m of it.
    assert!(after >= before - 1e-3, "similarity {before} -> {after}");
    assert!(-after.ln() < 1.0, "{} m from the table", -after.ln());
    assert_feasible(&planner, &physics, &plan.path, "query");
    // The moved goal stays in a free cell reachable from the start.
    let grid = planner.initial_planner().grid();
    let reach = usanet::grid::reachable_from(grid, grid.cell_at(start).unwrap());
    let end = grid.cell_at(*plan.path.waypoints.last().unwrap()).unwrap();
    assert_eq!(reach.get(end), Some(&true));
    assert_eq!(plan.path.goal, *plan.path.waypoints.last().unwrap());
    assert!(matches!(
        planner.plan(start, &Goal::Query("a piano".into())),
        Err(PlanError::UnknownQuery { .. })
    ));
}

#[test]
fn gradient_planner_rejects_bad_configs() {
    let (_, field, _) = setup();
    for config in [
        GradientPlannerConfig {
            learning_rate: 0.0,
            ..GradientPlannerConfig::default()
        },
        GradientPlannerConfig {
            lambda_d: f32::NAN,
            ..GradientPlannerConfig::default()
        },
        GradientPlannerConfig {
            sample_heights_m: vec![],
            ..GradientPlannerConfig::default()
        },
    ] {
        let err = GradientPlanner::new(&field, Vec2::ZERO, Vec2::ONE, 0.0, config).unwrap_err();
        assert!(matches!(err, PlanError::Invalid(_)), "{err}");
    }
}

#[test]
fn gradient_path_bends_around_the_door_jamb_without_cutting_it() {
    let (_, field, physics) = setup();
    let planner = planner(&field);
    // Both ends low in their rooms: the grid path climbs to the door (y in [1.5, 2.5]) and
    // back down, bending around the jambs' lower corners at (3.95 | 4.05, 1.5). The length loss
    // pulls the waypoints towards those corners; the straight segments between them used to
    // cut through cells the grid marks occupied.
    let start = Vec2::new(1.0, 0.6);
    let goal = Vec2::new(7.0, 0.6);
    let plan = planner.plan_with_trace(start, &Goal::Point(goal)).unwrap();
    assert_eq!(plan.path.waypoints.first(), Some(&start));
    assert_eq!(plan.path.waypoints.last(), Some(&goal));
    assert_feasible(&planner, &physics, &plan.path, "door jamb");
    // Through the door, clear of the jambs.
    let crossing = plan
        .path
        .waypoints
        .windows(2)
        .find(|w| (w[0].x - 4.0) * (w[1].x - 4.0) <= 0.0)
        .unwrap();
    let t = (4.0 - crossing[0].x) / (crossing[1].x - crossing[0].x);
    let y = crossing[0].y + t * (crossing[1].y - crossing[0].y);
    assert!(y > 1.5 + 0.28 && y < 2.5 - 0.28, "door crossing at y = {y}");
    // Never longer than the smoothed 10 cm grid path on the same pair, and shorter than the
    // unsmoothed one it started from.
    let grid = smoothed_grid(&field)
        .plan(start, &Goal::Point(goal))
        .unwrap();
    assert!(
        plan.path.length_m() <= grid.length_m() + 1e-4,
        "gradient {} vs smoothed grid {}",
        plan.path.length_m(),
        grid.length_m(),
    );
    assert!(plan.path.length_m() < plan.initial.length_m());
}

#[test]
fn aggressive_steps_never_pull_segments_through_the_walls() {
    let (_, field, physics) = setup();
    let grid_planner = smoothed_grid(&field);
    // Steps of up to half a metre and a length weight 20 times the paper's: waypoints jump
    // across the jambs, and with plain Adam (no reverts) the whole path snaps towards the
    // straight line through the wall. Before the segment checks these paths collided.
    let configs = [
        GradientPlannerConfig {
            learning_rate: 0.5,
            lambda_d: 500.0,
            max_steps: 300,
            ..GradientPlannerConfig::default()
        },
        GradientPlannerConfig {
            learning_rate: 0.3,
            lambda_d: 200.0,
            lambda_o: 0.0,
            clearance_m: 0.0,
            max_steps: 300,
            ..GradientPlannerConfig::default()
        },
        GradientPlannerConfig {
            learning_rate: 0.5,
            lambda_d: 500.0,
            max_steps: 300,
            revert_colliding_waypoints: false,
            ..GradientPlannerConfig::default()
        },
    ];
    for (c, config) in configs.into_iter().enumerate() {
        let planner = planner_with(&field, config);
        for (start, goal) in [
            (Vec2::new(1.0, 0.6), Vec2::new(7.0, 0.6)),
            (Vec2::new(1.0, 3.4), Vec2::new(7.0, 0.6)),
            (Vec2::new(1.0, 1.0), Vec2::new(7.0, 3.3)),
        ] {
            let what = format!("config {c}, {start:?} -> {goal:?}");
            let plan = planner.plan_with_trace(start, &Goal::Point(goal)).unwrap();
            assert_eq!(plan.path.waypoints.first(), Some(&start), "{what}");
            assert_eq!(plan.path.waypoints.last(), Some(&goal), "{what}");
            assert_feasible(&planner, &physics, &plan.path, &what);
            let grid = grid_planner.plan(start, &Goal::Point(goal)).unwrap();
            assert!(
                plan.path.length_m() <= grid.length_m() + 1e-4,
                "{what}: gradient {} vs smoothed grid {}",
                plan.path.length_m(),
                grid.length_m()
            );
        }
    }
}

#[test]
fn random_pairs_are_feasible_and_never_longer_than_the_grid_path() {
    let (_, field, physics) = setup();
    let planner = planner(&field);
    let grid_planner = smoothed_grid(&field);
    let mut state = 7u64;
    let mut next = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 33) as f32 / (1u64 << 31) as f32
    };
    let mut pairs = 0;
    while pairs < 30 {
        let start = Vec2::new(next() * 8.0, next() * 4.0);
        let goal = Vec2::new(next() * 8.0, next() * 4.0);
        let Ok(grid) = grid_planner.plan(start, &Goal::Point(goal)) else {
            continue; // occupied or walled-off ends
        };
        pairs += 1;
        let what = format!("{start:?} -> {goal:?}");
        let plan = planner.plan_with_trace(start, &Goal::Point(goal)).unwrap();
        // Ends within the buffer of a wall: the grid path squeezes (the narrow grid's
        // clearance) there.
        let buffered = grid_planner.traversability().grid();
        let squeezed = grid
            .waypoints
            .windows(2)
            .any(|w| !segment_is_free(buffered, w[0], w[1]));
        assert_feasible_on(&planner, &physics, &plan.path, &what, squeezed);
        assert!(
            plan.path.length_m() <= grid.length_m() + 1e-4,
            "{what}: gradient {} vs smoothed grid {}",
            plan.path.length_m(),
            grid.length_m()
        );
        // Deterministic: the same plan again.
        assert_eq!(
            planner.plan_with_trace(start, &Goal::Point(goal)).unwrap(),
            plan
        );
    }
}
