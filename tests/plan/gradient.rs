//! The gradient planner on the exact field of a box scene, checked with rapier.

use usanet::math::{Vec2, Vec3};
use usanet::plan::{Goal, GradientPlanner, GradientPlannerConfig, PlanError, Planner, SceneField};

use super::setup;

fn planner(
    field: &usanet::plan::GroundTruthField,
) -> GradientPlanner<'_, usanet::plan::GroundTruthField> {
    GradientPlanner::new(
        field,
        Vec2::new(-0.1, -0.1),
        Vec2::new(8.1, 4.1),
        0.0,
        GradientPlannerConfig {
            max_steps: 300,
            ..GradientPlannerConfig::default()
        },
    )
    .unwrap()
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
    assert_eq!(plan.path.waypoints.len(), plan.initial.waypoints.len());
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
            let d = field.sdf(&[Vec3::new(p.x, p.y, *h)])[0];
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
    let planner = planner(&field);
    let start = Vec2::new(1.0, 1.0);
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
    assert!(
        physics
            .first_collision_along(&plan.path.as_arrays())
            .unwrap()
            .is_none()
    );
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
