//! Narrow passages and small goal objects: a door the planner's buffer closes but the robot
//! fits through, and a thin object against a wall that a text goal must find.

use usanet::math::{Vec2, Vec3};
use usanet::physics::{PhysicsScene, RobotConfig};
use usanet::plan::{
    Goal, GridPlanner, GridPlannerConfig, GroundTruthField, PlanError, Planner, SceneField,
};
use usanet::scene::{GroundTruth, Scene};

use crate::common::scene_of_boxes;

/// Two 4 m x 4 m rooms joined at x = 4 by a door `width_m` wide centred on y = 2, a box
/// table in the right room.
fn rooms_with_door(width_m: f32) -> Scene {
    let (a, b) = (2.0 - 0.5 * width_m, 2.0 + 0.5 * width_m);
    scene_of_boxes(&[
        (
            "floor",
            Vec3::new(-0.1, -0.1, -0.1),
            Vec3::new(8.1, 4.1, 0.0),
        ),
        ("wall", Vec3::new(-0.1, -0.1, 0.0), Vec3::new(8.1, 0.0, 2.5)),
        ("wall", Vec3::new(-0.1, 4.0, 0.0), Vec3::new(8.1, 4.1, 2.5)),
        ("wall", Vec3::new(-0.1, 0.0, 0.0), Vec3::new(0.0, 4.0, 2.5)),
        ("wall", Vec3::new(8.0, 0.0, 0.0), Vec3::new(8.1, 4.0, 2.5)),
        ("wall", Vec3::new(3.95, 0.0, 0.0), Vec3::new(4.05, a, 2.5)),
        ("wall", Vec3::new(3.95, b, 0.0), Vec3::new(4.05, 4.0, 2.5)),
        ("table", Vec3::new(5.5, 1.5, 0.0), Vec3::new(6.5, 2.5, 0.75)),
    ])
}

/// A grid planner over the two rooms of [`rooms_with_door`].
fn planner_with(
    field: &GroundTruthField,
    config: GridPlannerConfig,
) -> GridPlanner<'_, GroundTruthField> {
    GridPlanner::new(
        field,
        Vec2::new(-0.1, -0.1),
        Vec2::new(8.1, 4.1),
        0.0,
        config,
    )
    .unwrap()
}

fn planner(
    field: &GroundTruthField,
    narrow_buffer_m: Option<f32>,
) -> GridPlanner<'_, GroundTruthField> {
    planner_with(
        field,
        GridPlannerConfig {
            narrow_buffer_m,
            ..GridPlannerConfig::default()
        },
    )
}

#[test]
fn a_door_the_buffer_closes_is_passed_squeezing_only_there() {
    // 0.70 m: the robot (0.56 m across) fits with 7 cm to spare on each side, less than the
    // planner's 5 cm buffer plus its cells need.
    let scene = rooms_with_door(0.70);
    let field = GroundTruthField::new(&scene).unwrap();
    let physics = PhysicsScene::new(&scene, RobotConfig::default()).unwrap();
    let (start, goal) = (Vec2::new(1.0, 1.0), Vec2::new(7.0, 3.3));
    // With the full buffer only, the door is closed: the scene tests what it should.
    let strict = planner(&field, None);
    assert!(matches!(
        strict.plan(start, &Goal::Point(goal)),
        Err(PlanError::Unreachable { .. })
    ));
    let path = planner(&field, GridPlannerConfig::default().narrow_buffer_m)
        .plan(start, &Goal::Point(goal))
        .unwrap();
    assert_eq!(path.waypoints.first(), Some(&start));
    assert_eq!(path.waypoints.last(), Some(&goal));
    let hit = physics.first_collision_along(&path.as_arrays()).unwrap();
    assert!(
        hit.is_none(),
        "the path through the narrow door collides: {hit:?}"
    );
    // Away from the door the path keeps the full buffer (less the fine cells' half
    // diagonal): it squeezes only where it must.
    let truth = GroundTruth::new(&scene).unwrap();
    for w in path.waypoints.windows(2) {
        for k in 0..=10 {
            let p = w[0] + (w[1] - w[0]) * (k as f32 / 10.0);
            let d = truth.distance(Vec3::new(p.x, p.y, 0.5)).distance_m();
            if (p.x - 4.0).abs() > 0.6 {
                assert!(d > 0.33 - 0.036, "{p:?} only {d} m from an obstacle");
            }
        }
    }
    // A text goal behind the door: the table, from the left room.
    let to_table = planner(&field, GridPlannerConfig::default().narrow_buffer_m)
        .plan(start, &Goal::Query("the table".into()))
        .unwrap();
    let end = *to_table.waypoints.last().unwrap();
    assert!(end.x > 4.5, "the text goal stays in the left room: {end:?}");
    assert!(
        physics
            .first_collision_along(&to_table.as_arrays())
            .unwrap()
            .is_none()
    );
}

#[test]
fn a_door_narrower_than_the_robot_stays_closed() {
    let scene = rooms_with_door(0.5);
    let field = GroundTruthField::new(&scene).unwrap();
    let p = planner(&field, Some(0.0));
    assert!(matches!(
        p.plan(Vec2::new(1.0, 1.0), &Goal::Point(Vec2::new(7.0, 3.3))),
        Err(PlanError::Unreachable { .. })
    ));
    // The text goal then stays on the reachable side, as near the table as it gets.
    let path = p
        .plan(Vec2::new(1.0, 1.0), &Goal::Query("the table".into()))
        .unwrap();
    assert!(path.waypoints.last().unwrap().x < 4.0);
}

/// The exact SDF; similarity `high` within 0.1 m of a thin pole standing against the wall,
/// `broad` within 0.1 m of a sofa, and -0.5 elsewhere: what a learned map gives a bicycle
/// leaning on a wall (a few samples classified as it, among many wall samples) next to an
/// object the query matches weakly but over a large surface.
struct PoleAndSofa {
    exact: GroundTruthField,
    pole: GroundTruth,
    sofa: GroundTruth,
}

impl SceneField for PoleAndSofa {
    fn sdf(&self, points: &[Vec3]) -> Result<Vec<f32>, PlanError> {
        self.exact.sdf(points)
    }

    fn similarity(&self, points: &[Vec3], _query: &str) -> Result<Vec<f32>, PlanError> {
        Ok(points
            .iter()
            .map(|&p| {
                if self.pole.distance(p).distance_m() < 0.1 {
                    0.9
                } else if self.sofa.distance(p).distance_m() < 0.1 {
                    0.3
                } else {
                    -0.5
                }
            })
            .collect())
    }
}

#[test]
fn a_thin_object_against_a_wall_wins_over_a_broad_weak_match() {
    let pole = ("pole", Vec3::new(1.0, 3.85, 0.0), Vec3::new(1.1, 3.95, 1.0));
    let sofa = ("sofa", Vec3::new(2.5, 0.5, 0.0), Vec3::new(3.5, 1.3, 0.8));
    let scene = scene_of_boxes(&[
        (
            "floor",
            Vec3::new(-0.1, -0.1, -0.1),
            Vec3::new(4.1, 4.1, 0.0),
        ),
        ("wall", Vec3::new(-0.1, -0.1, 0.0), Vec3::new(4.1, 0.0, 2.5)),
        ("wall", Vec3::new(-0.1, 4.0, 0.0), Vec3::new(4.1, 4.1, 2.5)),
        ("wall", Vec3::new(-0.1, 0.0, 0.0), Vec3::new(0.0, 4.0, 2.5)),
        ("wall", Vec3::new(4.0, 0.0, 0.0), Vec3::new(4.1, 4.0, 2.5)),
        pole,
        sofa,
    ]);
    let only = |b: (&str, Vec3, Vec3)| GroundTruth::new(&scene_of_boxes(&[b])).unwrap();
    let field = PoleAndSofa {
        exact: GroundTruthField::new(&scene).unwrap(),
        pole: only(pole),
        sofa: only(sofa),
    };
    let planner = GridPlanner::new(
        &field,
        Vec2::new(-0.1, -0.1),
        Vec2::new(4.1, 4.1),
        0.0,
        GridPlannerConfig::default(),
    )
    .unwrap();
    let goal = planner
        .query_goal(Vec2::new(3.0, 2.5), "the bicycle")
        .unwrap();
    let d = field
        .pole
        .distance(Vec3::new(goal.x, goal.y, 0.5))
        .distance_m();
    assert!(d < 1.0, "goal {goal:?} is {d} m from the pole");
}

#[test]
fn a_coarse_grid_ends_at_the_goal_it_was_asked_for() {
    let scene = rooms_with_door(1.2);
    let field = GroundTruthField::new(&scene).unwrap();
    let physics = PhysicsScene::new(&scene, RobotConfig::default()).unwrap();
    // 0.40 m from the top wall: free for the robot (radius 0.28 m + buffer 0.05 m), but the
    // 40 cm cell holding it reaches to 0.10 m from the wall and is blocked, so the search
    // snaps the goal to the next cell's centre, 0.30 m short.
    let (start, goal) = (Vec2::new(1.0, 1.0), Vec2::new(2.1, 3.6));
    let coarse = |cell_m| {
        planner_with(
            &field,
            GridPlannerConfig {
                cell_m,
                snap_m: 0.5,
                ..GridPlannerConfig::default()
            },
        )
    };
    for cell_m in [0.1, 0.2, 0.4] {
        let planner = coarse(cell_m);
        let path = planner.plan(start, &Goal::Point(goal)).unwrap();
        assert_eq!(path.waypoints.last(), Some(&goal), "{cell_m} m cells");
        assert_eq!(path.goal, goal);
        assert!(
            physics
                .first_collision_along(&path.as_arrays())
                .unwrap()
                .is_none(),
            "{cell_m} m cells: the path to the goal collides"
        );
    }
    // A goal the robot does not fit at (0.2 m from the wall) is still snapped, not reached.
    let planner = coarse(0.4);
    let near_wall = Vec2::new(2.1, 3.8);
    let path = planner.plan(start, &Goal::Point(near_wall)).unwrap();
    assert_ne!(path.goal, near_wall);
    assert!(path.goal.y < 3.67, "{:?}", path.goal);
}
