//! Planners on the exact scene field, checked with rapier sweeps and geodesic distances.

use usanet::grid::distance_field;
use usanet::math::{Vec2, Vec3};
use usanet::physics::{PhysicsScene, RobotConfig};
use usanet::plan::{
    BaselinePlanner, Goal, GridPlanner, GridPlannerConfig, GroundTruthField, PlanError, Planner,
    SceneField,
};
use usanet::sensor::free_space_grid;

use crate::sensor::trajectory::two_rooms;

mod gradient;
mod passages;
pub(crate) mod structured;
mod trained;
mod traversability;

pub(crate) fn setup() -> (usanet::scene::Scene, GroundTruthField, PhysicsScene) {
    let scene = two_rooms();
    let field = GroundTruthField::new(&scene).unwrap();
    let physics = PhysicsScene::new(&scene, RobotConfig::default()).unwrap();
    (scene, field, physics)
}

#[test]
fn grid_planner_goes_through_the_door_without_collisions() {
    let (_, field, physics) = setup();
    for cell in [0.1, 0.2] {
        let config = GridPlannerConfig {
            cell_m: cell,
            ..GridPlannerConfig::default()
        };
        let planner = GridPlanner::new(
            &field,
            Vec2::new(-0.1, -0.1),
            Vec2::new(8.1, 4.1),
            0.0,
            config,
        )
        .unwrap();
        let start = Vec2::new(1.0, 1.0);
        let goal = Vec2::new(7.0, 3.3);
        let path = planner.plan(start, &Goal::Point(goal)).unwrap();
        assert_eq!(path.waypoints.first(), Some(&start));
        assert_eq!(path.waypoints.last(), Some(&goal));
        // Through the door: the path crosses x = 4 between y = 1.5 and 2.5.
        let crossing = path
            .waypoints
            .windows(2)
            .find(|w| (w[0].x - 4.0) * (w[1].x - 4.0) <= 0.0)
            .unwrap();
        let t = (4.0 - crossing[0].x) / (crossing[1].x - crossing[0].x);
        let y = crossing[0].y + t * (crossing[1].y - crossing[0].y);
        assert!(y > 1.5 + 0.28 && y < 2.5 - 0.28, "door crossing at y = {y}");
        // rapier: the swept robot never touches anything.
        let hit = physics.first_collision_along(&path.as_arrays()).unwrap();
        assert!(hit.is_none(), "{cell} m grid path collides: {hit:?}");
        // Near-optimal: within 10 % of the geodesic on the exact free space at 5 cm.
        let free = free_space_grid(&physics, 0.05, 0.0).unwrap();
        let field_m = distance_field(&free, &[free.cell_at(start).unwrap()]);
        let geodesic = field_m.data[free.index(free.cell_at(goal).unwrap())];
        assert!(path.length_m() >= (goal - start).length());
        assert!(
            path.length_m() < geodesic * 1.1,
            "{} vs geodesic {geodesic}",
            path.length_m()
        );
        assert_eq!(planner.name(), format!("grid {:.0} cm", cell * 100.0));
    }
}

#[test]
fn text_goals_reach_the_object() {
    let (scene, field, physics) = setup();
    let planner = GridPlanner::new(
        &field,
        Vec2::new(-0.1, -0.1),
        Vec2::new(8.1, 4.1),
        0.0,
        GridPlannerConfig::default(),
    )
    .unwrap();
    let path = planner
        .plan(Vec2::new(1.0, 1.0), &Goal::Query("go to the table".into()))
        .unwrap();
    let end = path.waypoints.last().copied().unwrap();
    let table = scene.objects.iter().find(|o| o.label == "table").unwrap();
    let single =
        usanet::scene::GroundTruth::new(&usanet::scene::Scene::from_objects(vec![table.clone()]))
            .unwrap();
    let d = single.distance(Vec3::new(end.x, end.y, 0.5)).distance_m();
    assert!(d < 1.0, "ObjectNav success: {d} m from the table");
    assert!(
        physics
            .first_collision_along(&path.as_arrays())
            .unwrap()
            .is_none()
    );
    let err = planner
        .plan(Vec2::new(1.0, 1.0), &Goal::Query("the piano".into()))
        .unwrap_err();
    assert!(matches!(err, PlanError::UnknownQuery { .. }));
    assert!(err.to_string().contains("table"), "{err}");
}

#[test]
fn typed_errors_for_bad_starts_and_goals() {
    let (_, field, _) = setup();
    let planner = GridPlanner::new(
        &field,
        Vec2::new(-0.1, -0.1),
        Vec2::new(8.1, 4.1),
        0.0,
        GridPlannerConfig::default(),
    )
    .unwrap();
    let p = |s: Vec2, g: Vec2| planner.plan(s, &Goal::Point(g)).unwrap_err();
    assert!(matches!(
        p(Vec2::new(4.0, 0.5), Vec2::new(1.0, 1.0)),
        PlanError::StartOccupied(_)
    ));
    assert!(matches!(
        p(Vec2::new(1.0, 1.0), Vec2::new(6.0, 2.0)),
        PlanError::GoalOccupied(_)
    ));
    assert!(matches!(
        p(Vec2::new(1.0, 1.0), Vec2::new(20.0, 2.0)),
        PlanError::GoalOutside(_)
    ));
    assert!(matches!(
        p(Vec2::new(f32::NAN, 1.0), Vec2::new(1.0, 2.0)),
        PlanError::Invalid(_)
    ));
    let bad = GridPlannerConfig {
        cell_m: -1.0,
        ..GridPlannerConfig::default()
    };
    assert!(GridPlanner::new(&field, Vec2::ZERO, Vec2::ONE, 0.0, bad).is_err());
}

#[test]
fn baseline_plans_on_an_occupancy_grid_and_has_no_semantics() {
    let (_, _, physics) = setup();
    let grid = free_space_grid(&physics, 0.1, 0.05).unwrap();
    let baseline = BaselinePlanner::new(grid);
    let path = baseline
        .plan(Vec2::new(1.0, 1.0), &Goal::Point(Vec2::new(7.0, 3.3)))
        .unwrap();
    assert!(
        physics
            .first_collision_along(&path.as_arrays())
            .unwrap()
            .is_none()
    );
    assert_eq!(
        baseline.plan(Vec2::new(1.0, 1.0), &Goal::Query("table".into())),
        Err(PlanError::NoSemantics("baseline 10 cm".into()))
    );
    // Walled-off goal (outside the building) is unreachable or outside.
    assert!(
        baseline
            .plan(Vec2::new(1.0, 1.0), &Goal::Point(Vec2::new(8.05, 2.0)))
            .is_err()
    );
}

#[test]
fn snapping_moves_occupied_starts_and_goals_to_the_nearest_free_cell() {
    let (_, field, _) = setup();
    let config = GridPlannerConfig {
        snap_m: 0.7,
        ..GridPlannerConfig::default()
    };
    let planner = GridPlanner::new(
        &field,
        Vec2::new(-0.1, -0.1),
        Vec2::new(8.1, 4.1),
        0.0,
        config,
    )
    .unwrap();
    // Start inside the door wall (x in [3.95, 4.05]); the nearest free cell centres are
    // 0.05 + 0.33 = 0.38 m or more away, within 0.7 m.
    let start = Vec2::new(4.0, 0.5);
    let goal = Vec2::new(5.6, 2.0); // inside the table, 0.1 m from its edge: snaps too
    let path = planner.plan(start, &Goal::Point(goal)).unwrap();
    assert_eq!(path.waypoints[0], start);
    let end = *path.waypoints.last().unwrap();
    assert_eq!(path.goal, end);
    let d = (end - goal).length();
    assert!(d > 0.1 + 0.33 && d <= 0.7 + 1e-4, "goal moved {d} m");
    assert!(field.sdf(&[Vec3::new(end.x, end.y, 0.35)]).unwrap()[0] >= 0.33);
    // Too far to snap: a point 2 m inside nothing free stays an error.
    let strict = GridPlanner::new(
        &field,
        Vec2::new(-0.1, -0.1),
        Vec2::new(8.1, 4.1),
        0.0,
        GridPlannerConfig {
            snap_m: 0.1,
            ..GridPlannerConfig::default()
        },
    )
    .unwrap();
    assert!(matches!(
        strict.plan(start, &Goal::Point(Vec2::new(1.0, 1.0))),
        Err(PlanError::StartOccupied(_))
    ));
}
