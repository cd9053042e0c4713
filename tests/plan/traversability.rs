//! The traversability grid against rapier: low obstacles are seen, drivable rugs are not, and a
//! map's observed space keeps a noisy map's door open and its walls closed.

use std::sync::Arc;

use usanet::map::{InMemoryData, ObservedSpace, ObservedSpaceConfig};
use usanet::math::{Vec2, Vec3};
use usanet::physics::{PhysicsScene, RobotConfig};
use usanet::plan::{
    Goal, GridPlanner, GridPlannerConfig, GroundTruthField, PlanError, Planner, SceneField,
};
use usanet::sensor::{CaptureConfig, NoiseConfig};

use crate::sensor::trajectory::two_rooms;

/// A 6 m x 2.6 m corridor with a 8 cm high box in its middle and a 1.5 cm rug across it.
fn corridor_with_a_low_box() -> usanet::scene::Scene {
    crate::common::scene_of_boxes(&[
        (
            "floor",
            Vec3::new(-0.1, -0.1, -0.1),
            Vec3::new(6.1, 2.7, 0.0),
        ),
        ("wall", Vec3::new(-0.1, -0.1, 0.0), Vec3::new(6.1, 0.0, 2.5)),
        ("wall", Vec3::new(-0.1, 2.6, 0.0), Vec3::new(6.1, 2.7, 2.5)),
        ("wall", Vec3::new(-0.1, 0.0, 0.0), Vec3::new(0.0, 2.6, 2.5)),
        ("wall", Vec3::new(6.0, 0.0, 0.0), Vec3::new(6.1, 2.6, 2.5)),
        (
            "basket",
            Vec3::new(2.9, 1.2, 0.0),
            Vec3::new(3.1, 1.4, 0.08),
        ),
        ("rug", Vec3::new(1.0, 0.0, 0.0), Vec3::new(2.0, 2.6, 0.015)),
    ])
}

#[test]
fn the_oracle_grid_avoids_a_low_box_and_drives_over_a_rug() {
    let scene = corridor_with_a_low_box();
    let field = GroundTruthField::new(&scene).unwrap();
    let physics = PhysicsScene::new(&scene, RobotConfig::cylinder(0.28)).unwrap();
    let (start, goal) = (Vec2::new(0.7, 1.3), Vec2::new(5.3, 1.3));
    // The straight line hits the box (a sanity check of the scene).
    assert!(
        physics
            .first_collision_along(&[start.to_array(), goal.to_array()])
            .unwrap()
            .is_some()
    );
    for cell in [0.1, 0.2] {
        let planner = GridPlanner::new(
            &field,
            Vec2::new(-0.1, -0.1),
            Vec2::new(6.1, 2.7),
            0.0,
            GridPlannerConfig {
                cell_m: cell,
                ..GridPlannerConfig::default()
            },
        )
        .unwrap();
        let grid = planner.grid();
        // The box blocks its cell; the rug does not block the corridor.
        assert!(!grid.is_free(grid.cell_at(Vec2::new(3.0, 1.3)).unwrap()));
        assert!(grid.is_free(grid.cell_at(Vec2::new(1.5, 1.3)).unwrap()));
        assert!(grid.is_free(grid.cell_at(Vec2::new(1.5, 0.5)).unwrap()));
        let path = planner.plan(start, &Goal::Point(goal)).unwrap();
        let hit = physics.first_collision_along(&path.as_arrays()).unwrap();
        assert!(hit.is_none(), "{cell} m path touches the box: {hit:?}");
    }
}

/// The exact field with its SDF shifted by `offset_m`, optionally with an observed space: a
/// stand-in for a learned map that is too pessimistic (negative offset: closes doors) or too
/// optimistic (positive: thins walls).
struct ShiftedField {
    exact: GroundTruthField,
    offset_m: f32,
    observed: Option<ObservedSpace>,
}

impl SceneField for ShiftedField {
    fn sdf(&self, points: &[Vec3]) -> Result<Vec<f32>, PlanError> {
        Ok(self
            .exact
            .sdf(points)?
            .into_iter()
            .map(|d| d + self.offset_m)
            .collect())
    }

    fn similarity(&self, points: &[Vec3], query: &str) -> Result<Vec<f32>, PlanError> {
        self.exact.similarity(points, query)
    }

    fn observed(&self) -> Option<&ObservedSpace> {
        self.observed.as_ref()
    }
}

/// A realsense-noise scan of the two rooms, as the map trainer sees it.
fn scanned_two_rooms() -> (usanet::scene::Scene, ObservedSpace) {
    let scene = two_rooms();
    let config = CaptureConfig {
        frames: 60,
        width: 64,
        height: 48,
        noise: NoiseConfig::realsense(),
        ..CaptureConfig::default()
    };
    let data = InMemoryData::capture(
        Arc::new(scene.clone()),
        "two rooms",
        &config,
        &usanet::progress::Silent,
    )
    .unwrap();
    let observed = ObservedSpace::from_data(&data, ObservedSpaceConfig::default()).unwrap();
    (scene, observed)
}

fn door_crossing_y(path: &[Vec2]) -> f32 {
    let w = path
        .windows(2)
        .find(|w| (w[0].x - 4.0) * (w[1].x - 4.0) <= 0.0)
        .expect("the path crosses x = 4");
    let t = (4.0 - w[0].x) / (w[1].x - w[0].x);
    w[0].y + t * (w[1].y - w[0].y)
}

/// The path touches nothing (rapier) and crosses the wall at x = 4 inside the door.
fn assert_through_the_door_untouched(physics: &PhysicsScene, path: &usanet::plan::PlannedPath) {
    let hit = physics.first_collision_along(&path.as_arrays()).unwrap();
    assert!(hit.is_none(), "{hit:?}");
    let y = door_crossing_y(&path.waypoints);
    assert!(y > 1.5 + 0.28 && y < 2.5 - 0.28, "door crossing at y = {y}");
}

#[test]
fn a_scan_keeps_a_pessimistic_maps_door_open_and_an_optimistic_maps_walls_closed() {
    let (scene, observed) = scanned_two_rooms();
    assert!(observed.floor_z.abs() < 0.02, "floor {}", observed.floor_z);
    let physics = PhysicsScene::new(&scene, RobotConfig::cylinder(0.28)).unwrap();
    let (lo, hi) = (Vec2::new(-0.1, -0.1), Vec2::new(8.1, 4.1));
    // Both ends below the door, so the path turns around the door frame.
    let (start, goal) = (Vec2::new(2.0, 0.6), Vec2::new(6.0, 0.6));
    let plan = |offset_m: f32, observed: Option<ObservedSpace>| {
        let field = ShiftedField {
            exact: GroundTruthField::new(&scene).unwrap(),
            offset_m,
            observed,
        };
        // The buffer in full: this is about what the SDF and the scan decide (the narrow
        // search would squeeze through the pessimistic door).
        let config = GridPlannerConfig {
            narrow_buffer_m: None,
            ..GridPlannerConfig::default()
        };
        let planner = GridPlanner::new(&field, lo, hi, 0.0, config)?;
        planner.plan(start, &Goal::Point(goal))
    };
    // 15 cm too pessimistic: the 1 m door (0.34 m of room for the 0.66 m robot) closes.
    let closed = plan(-0.15, None);
    assert!(
        matches!(closed, Err(PlanError::Unreachable { .. })),
        "{closed:?}"
    );
    // With the scan's carving it is open again, and the path touches nothing.
    let path = plan(-0.15, Some(observed.clone())).unwrap();
    assert_through_the_door_untouched(&physics, &path);
    // 25 cm too optimistic: the SDF alone lets the robot graze the door frame.
    let optimistic = plan(0.25, None).unwrap();
    assert!(
        physics
            .first_collision_along(&optimistic.as_arrays())
            .unwrap()
            .is_some(),
        "an optimistic SDF alone should cut the door frame's corner"
    );
    // The scan's obstacle points keep the walls closed: through the door, no contact.
    let path = plan(0.25, Some(observed)).unwrap();
    assert_through_the_door_untouched(&physics, &path);
}

/// A 4 m x 3 m room with a wall cabinet 1.5-2.0 m above the floor, nothing below it.
fn room_with_a_wall_cabinet() -> usanet::scene::Scene {
    crate::common::scene_of_boxes(&[
        (
            "floor",
            Vec3::new(-0.1, -0.1, -0.1),
            Vec3::new(4.1, 3.1, 0.0),
        ),
        ("wall", Vec3::new(-0.1, -0.1, 0.0), Vec3::new(4.1, 0.0, 2.5)),
        ("wall", Vec3::new(-0.1, 3.0, 0.0), Vec3::new(4.1, 3.1, 2.5)),
        ("wall", Vec3::new(-0.1, 0.0, 0.0), Vec3::new(0.0, 3.0, 2.5)),
        ("wall", Vec3::new(4.0, 0.0, 0.0), Vec3::new(4.1, 3.0, 2.5)),
        (
            "cabinet",
            Vec3::new(3.0, 2.6, 1.5),
            Vec3::new(3.8, 3.0, 2.0),
        ),
    ])
}

/// The exact SDF with a learned map's kind of semantics: unit embeddings in two dimensions,
/// `[1, 0]` within 0.1 m of the cabinet and `[0, 1]` elsewhere; queries naming the cabinet
/// embed to `[1, 0]`, others to `[0, 1]`. With `indexed`, it offers the embeddings to planners
/// ([`SceneField::embeddings`]); `similarity_calls` counts the one-by-one scorings.
struct EmbeddedField {
    exact: GroundTruthField,
    cabinet: usanet::scene::GroundTruth,
    indexed: bool,
    similarity_calls: std::sync::atomic::AtomicUsize,
}

impl EmbeddedField {
    fn new(scene: &usanet::scene::Scene, indexed: bool) -> Self {
        let cabinet = scene.objects.iter().find(|o| o.label == "cabinet").unwrap();
        Self {
            exact: GroundTruthField::new(scene).unwrap(),
            cabinet: usanet::scene::GroundTruth::new(&usanet::scene::Scene::from_objects(vec![
                cabinet.clone(),
            ]))
            .unwrap(),
            indexed,
            similarity_calls: 0.into(),
        }
    }

    fn embedding(&self, p: Vec3) -> [f32; 2] {
        if self.cabinet.distance(p).distance_m() < 0.1 {
            [1.0, 0.0]
        } else {
            [0.0, 1.0]
        }
    }

    fn text(query: &str) -> [f32; 2] {
        if query.contains("cabinet") || query.contains("cupboard") {
            [2.0, 0.0]
        } else {
            [0.0, 2.0]
        }
    }
}

impl SceneField for EmbeddedField {
    fn sdf(&self, points: &[Vec3]) -> Result<Vec<f32>, PlanError> {
        self.exact.sdf(points)
    }

    fn similarity(&self, points: &[Vec3], query: &str) -> Result<Vec<f32>, PlanError> {
        self.similarity_calls
            .fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        let q = Self::text(query);
        Ok(points
            .iter()
            .map(|p| {
                let e = self.embedding(*p);
                (e[0] * q[0] + e[1] * q[1]) / 2.0
            })
            .collect())
    }

    fn embeddings(&self, points: &[Vec3]) -> Option<Result<Vec<f32>, PlanError>> {
        self.indexed
            .then(|| Ok(points.iter().flat_map(|p| self.embedding(*p)).collect()))
    }

    fn query_embedding(&self, query: &str) -> Option<Result<Vec<f32>, PlanError>> {
        self.indexed.then(|| Ok(Self::text(query).to_vec()))
    }
}

#[test]
fn a_wall_cabinet_above_the_robot_is_a_text_goal_scored_from_the_embedding_index() {
    let scene = room_with_a_wall_cabinet();
    let physics = PhysicsScene::new(&scene, RobotConfig::cylinder(0.28)).unwrap();
    let start = Vec2::new(0.6, 0.6);
    let mut goals = Vec::new();
    for indexed in [true, false] {
        let field = EmbeddedField::new(&scene, indexed);
        let planner = GridPlanner::new(
            &field,
            Vec2::new(-0.1, -0.1),
            Vec2::new(4.1, 3.1),
            0.0,
            GridPlannerConfig::default(),
        )
        .unwrap();
        let calls = field
            .similarity_calls
            .load(std::sync::atomic::Ordering::SeqCst);
        for query in ["the cabinet", "the cupboard"] {
            let path = planner.plan(start, &Goal::Query(query.into())).unwrap();
            let end = path.waypoints.last().copied().unwrap();
            // The cabinet hangs above the robot's sample heights (to 1.35 m): only the goal
            // heights see it. ObjectNav success: within 1 m of it on the floor plan.
            let below = field.cabinet.distance(Vec3::new(end.x, end.y, 1.75));
            assert!(
                below.distance_m() < 1.0,
                "{query}: goal {end:?} is {} m from the cabinet",
                below.distance_m()
            );
            assert!(
                physics
                    .first_collision_along(&path.as_arrays())
                    .unwrap()
                    .is_none()
            );
            goals.push(end);
        }
        let scored = field
            .similarity_calls
            .load(std::sync::atomic::Ordering::SeqCst)
            - calls;
        // With the index, no query is scored one by one; without it, each text once.
        assert_eq!(scored, if indexed { 0 } else { 2 }, "indexed: {indexed}");
    }
    // The index gives the same goals as scoring one by one.
    assert_eq!(goals[0], goals[2]);
    assert_eq!(goals[1], goals[3]);
}

/// The exact SDF; similarity 1 within 0.1 m of the box labelled "shelf", 0.5 near the box
/// labelled "stool", 0 elsewhere.
struct TwoPeaks {
    exact: GroundTruthField,
    shelf: usanet::scene::GroundTruth,
    stool: usanet::scene::GroundTruth,
}

impl SceneField for TwoPeaks {
    fn sdf(&self, points: &[Vec3]) -> Result<Vec<f32>, PlanError> {
        self.exact.sdf(points)
    }

    fn similarity(&self, points: &[Vec3], _query: &str) -> Result<Vec<f32>, PlanError> {
        Ok(points
            .iter()
            .map(|p| {
                if self.shelf.distance(*p).distance_m() < 0.1 {
                    1.0
                } else if self.stool.distance(*p).distance_m() < 0.1 {
                    0.5
                } else {
                    0.0
                }
            })
            .collect())
    }
}

#[test]
fn a_text_goal_in_an_alcove_too_narrow_for_the_robot_goes_as_close_as_it_can() {
    // A 6 m x 3 m room; a shelf at the end of a 0.5 m wide, 1.4 m deep alcove (the robot
    // needs 0.66 m), a weaker match (a stool) in the open.
    let scene = crate::common::scene_of_boxes(&[
        (
            "floor",
            Vec3::new(-0.1, -0.1, -0.1),
            Vec3::new(6.1, 3.1, 0.0),
        ),
        ("wall", Vec3::new(-0.1, -0.1, 0.0), Vec3::new(6.1, 0.0, 2.5)),
        ("wall", Vec3::new(-0.1, 3.0, 0.0), Vec3::new(6.1, 3.1, 2.5)),
        ("wall", Vec3::new(-0.1, 0.0, 0.0), Vec3::new(0.0, 3.0, 2.5)),
        ("wall", Vec3::new(6.0, 0.0, 0.0), Vec3::new(6.1, 3.0, 2.5)),
        ("wall", Vec3::new(0.9, 1.6, 0.0), Vec3::new(1.0, 3.0, 2.5)),
        ("wall", Vec3::new(1.5, 1.6, 0.0), Vec3::new(1.6, 3.0, 2.5)),
        ("shelf", Vec3::new(1.0, 2.8, 0.0), Vec3::new(1.5, 3.0, 0.5)),
        ("stool", Vec3::new(4.0, 0.0, 0.0), Vec3::new(4.4, 0.3, 0.45)),
    ]);
    let single = |label: &str| {
        usanet::scene::GroundTruth::new(&usanet::scene::Scene::from_objects(
            scene
                .objects
                .iter()
                .filter(|o| o.label == label)
                .cloned()
                .collect(),
        ))
        .unwrap()
    };
    let field = TwoPeaks {
        exact: GroundTruthField::new(&scene).unwrap(),
        shelf: single("shelf"),
        stool: single("stool"),
    };
    let planner = GridPlanner::new(
        &field,
        Vec2::new(-0.1, -0.1),
        Vec2::new(6.1, 3.1),
        0.0,
        GridPlannerConfig::default(),
    )
    .unwrap();
    let goal = planner
        .query_goal(Vec2::new(3.0, 1.0), "the shelf")
        .unwrap();
    let to =
        |g: &usanet::scene::GroundTruth| g.distance(Vec3::new(goal.x, goal.y, 0.3)).distance_m();
    // The nearest reachable cell to the shelf is ~1.1 m from it, beyond the 0.8 m reach: the
    // goal still goes there (the stool scores half as much), at the alcove's mouth.
    assert!(
        to(&field.shelf) < 1.3,
        "goal {goal:?}: {} m from the shelf",
        to(&field.shelf)
    );
    assert!(to(&field.stool) > 2.0, "goal {goal:?} went to the stool");
}

/// More than 5 cm (one cell of the observed space) outside the two rooms' outer walls.
fn beyond_the_walls(p: &Vec3) -> bool {
    p.x < -0.15 || p.y < -0.15 || p.x > 8.15 || p.y > 4.15
}

/// The exact field with the scan of the two rooms; similarity 0.9 outside the building
/// (behind its outer walls, where a learned map's embeddings are untrained), 0.3 near the
/// table, -0.5 elsewhere.
struct DecoyBehindTheWalls {
    exact: GroundTruthField,
    table: usanet::scene::GroundTruth,
    observed: ObservedSpace,
}

impl SceneField for DecoyBehindTheWalls {
    fn sdf(&self, points: &[Vec3]) -> Result<Vec<f32>, PlanError> {
        self.exact.sdf(points)
    }

    fn similarity(&self, points: &[Vec3], _query: &str) -> Result<Vec<f32>, PlanError> {
        Ok(points
            .iter()
            .map(|p| {
                if beyond_the_walls(p) {
                    0.9
                } else if self.table.distance(*p).distance_m() < 0.1 {
                    0.3
                } else {
                    -0.5
                }
            })
            .collect())
    }

    fn observed(&self) -> Option<&ObservedSpace> {
        Some(&self.observed)
    }
}

#[test]
fn text_goals_ignore_what_the_scan_never_saw_behind_the_walls() {
    let (scene, observed) = scanned_two_rooms();
    let table = scene
        .objects
        .iter()
        .find(|o| o.label == "table")
        .cloned()
        .unwrap();
    let table =
        usanet::scene::GroundTruth::new(&usanet::scene::Scene::from_objects(vec![table])).unwrap();
    let field = DecoyBehindTheWalls {
        exact: GroundTruthField::new(&scene).unwrap(),
        table,
        observed,
    };
    // The planner's rectangle reaches 0.5 m beyond the outer walls; samples count where the
    // scan's rays reached a tenth as often as the median column (off by default).
    let config = GridPlannerConfig {
        traversability: usanet::plan::TraversabilityConfig {
            goal_min_ray_share: 0.1,
            ..Default::default()
        },
        ..GridPlannerConfig::default()
    };
    let planner = GridPlanner::new(
        &field,
        Vec2::new(-0.6, -0.6),
        Vec2::new(8.6, 4.6),
        0.0,
        config,
    )
    .unwrap();
    let outside = planner
        .traversability()
        .surface_samples()
        .iter()
        .filter(|p| beyond_the_walls(p))
        .count();
    assert_eq!(outside, 0, "surface samples behind the outer walls");
    let goal = planner
        .query_goal(Vec2::new(1.0, 1.0), "the table")
        .unwrap();
    let d = field
        .table
        .distance(Vec3::new(goal.x, goal.y, 0.5))
        .distance_m();
    assert!(d < 1.0, "goal {goal:?} is {d} m from the table");
}

/// The webxr garage's property (issue 34) in a 6 m x 2.6 m corridor: floor clutter between the
/// robot's 2 cm ground clearance and the observed space's 3 cm step height, here a closed
/// 40 x 40 cm plate 2.5 cm above the floor, sunk 3 cm into it (the garage's pieces reach
/// 1.0-2.7 cm above its floor from below it).
fn corridor_with_a_floor_plate() -> usanet::scene::Scene {
    crate::common::scene_of_boxes(&[
        (
            "floor",
            Vec3::new(-0.1, -0.1, -0.1),
            Vec3::new(6.1, 2.7, 0.0),
        ),
        ("wall", Vec3::new(-0.1, -0.1, 0.0), Vec3::new(6.1, 0.0, 2.5)),
        ("wall", Vec3::new(-0.1, 2.6, 0.0), Vec3::new(6.1, 2.7, 2.5)),
        ("wall", Vec3::new(-0.1, 0.0, 0.0), Vec3::new(0.0, 2.6, 2.5)),
        ("wall", Vec3::new(6.0, 0.0, 0.0), Vec3::new(6.1, 2.6, 2.5)),
        (
            "plate",
            Vec3::new(2.8, 1.1, -0.03),
            Vec3::new(3.2, 1.5, 0.025),
        ),
    ])
}

#[test]
fn renderer_exact_field_rapier_and_a_clean_scan_agree_on_floor_clutter_above_the_clearance() {
    use usanet::physics::RobotPose;
    use usanet::sensor::{Camera, Intrinsics, Renderer};
    let scene = corridor_with_a_floor_plate();
    let plate_id = scene
        .objects
        .iter()
        .find(|o| o.label == "plate")
        .unwrap()
        .instance_id;
    let plate = Vec2::new(3.0, 1.3);
    // rapier: the robot over the plate touches it, and so does the straight corridor path.
    let physics = PhysicsScene::new(&scene, RobotConfig::cylinder(0.28)).unwrap();
    let over = RobotPose {
        x: plate.x,
        y: plate.y,
        yaw: 0.0,
    };
    assert!(
        physics.collides_at(over).unwrap(),
        "rapier misses the plate"
    );
    let (start, goal) = (Vec2::new(0.7, 1.3), Vec2::new(5.3, 1.3));
    assert!(
        physics
            .first_collision_along(&[start.to_array(), goal.to_array()])
            .unwrap()
            .is_some()
    );
    // The renderer sees the plate from the scan's head height, with the exact ray casts' depth.
    let exact = usanet::scene::GroundTruth::new(&scene).unwrap();
    let renderer = Renderer::new(Arc::new(scene.clone()));
    let eye = Vec3::new(1.2, 1.3, 1.32);
    let camera = Camera::look_at(Intrinsics::d435(64, 48), eye, Vec3::new(3.0, 1.3, 0.0)).unwrap();
    let frame = renderer.render(&camera);
    let mut plate_pixels = 0;
    for (i, (&depth, &id)) in frame.depth_m.iter().zip(&frame.instance_id).enumerate() {
        let (u, v) = (i as u32 % frame.width, i as u32 / frame.width);
        let hit = exact
            .cast_ray(eye, camera.pixel_direction(u, v), 100.0)
            .unwrap();
        assert!(
            (depth - hit.t).abs() < 1e-4 * hit.t.max(1.0),
            "pixel ({u}, {v})"
        );
        assert_eq!(id, hit.instance_id, "pixel ({u}, {v})");
        plate_pixels += usize::from(id == plate_id);
    }
    assert!(plate_pixels > 20, "{plate_pixels} pixels see the plate");
    // The exact field's grid blocks the plate, and its path touches nothing.
    let field = GroundTruthField::new(&scene).unwrap();
    let (lo, hi) = (Vec2::new(-0.1, -0.1), Vec2::new(6.1, 2.7));
    let planner = GridPlanner::new(&field, lo, hi, 0.0, GridPlannerConfig::default()).unwrap();
    assert!(
        !planner
            .grid()
            .is_free(planner.grid().cell_at(plate).unwrap())
    );
    let path = planner.plan(start, &Goal::Point(goal)).unwrap();
    assert!(
        physics
            .first_collision_along(&path.as_arrays())
            .unwrap()
            .is_none()
    );
}

/// Issue 34: a clean scan sees the plate (the test above), and the observed space a map plans
/// on keeps it. Its points are no hits (they do not clear the 3 cm step height), and its voxel
/// (3-13 cm) would get few hits against many misses of the rays that graze over it anyway; the
/// plate's columns are a raised floor: their floor points' mean height lies above the
/// floor around them. The webxr garage's floor clutter (1.0-2.7 cm) and the trimesh
/// apartment's 3 cm pedestal foot were lost the same way, and map paths touched them in
/// rapier.
#[test]
fn a_clean_scans_observed_space_keeps_floor_clutter_above_the_clearance() {
    let scene = corridor_with_a_floor_plate();
    let plate = Vec2::new(3.0, 1.3);
    let physics = PhysicsScene::new(&scene, RobotConfig::cylinder(0.28)).unwrap();
    let data = InMemoryData::capture(
        Arc::new(scene.clone()),
        "corridor with a plate",
        &CaptureConfig {
            frames: 60,
            width: 160,
            height: 120,
            noise: NoiseConfig::none(),
            ..CaptureConfig::default()
        },
        &usanet::progress::Silent,
    )
    .unwrap();
    let observed = ObservedSpace::from_data(&data, ObservedSpaceConfig::default()).unwrap();
    let i = observed.index_at(plate).unwrap();
    let raised_floor = usanet::plan::RaisedFloorConfig::default();
    let raised = observed.raised_columns(
        raised_floor.min_rise_m,
        raised_floor.min_points,
        raised_floor.sigmas,
        raised_floor.window_m,
    );
    assert!(raised[i], "the plate's column is not a raised floor");
    // The open floor of the corridor is not.
    let floor = observed.index_at(Vec2::new(1.5, 1.3)).unwrap();
    assert!(!raised[floor], "the corridor's floor counts as raised");
    // A map whose SDF misses the plate (the exact one 3 cm too optimistic) must plan around it
    // on the scan's evidence.
    let optimistic = ShiftedField {
        exact: GroundTruthField::new(&scene).unwrap(),
        offset_m: 0.03,
        observed: Some(observed),
    };
    let (lo, hi) = (Vec2::new(-0.1, -0.1), Vec2::new(6.1, 2.7));
    let planner = GridPlanner::new(&optimistic, lo, hi, 0.0, GridPlannerConfig::default()).unwrap();
    let (start, goal) = (Vec2::new(0.7, 1.3), Vec2::new(5.3, 1.3));
    let path = planner.plan(start, &Goal::Point(goal)).unwrap();
    let hit = physics.first_collision_along(&path.as_arrays()).unwrap();
    assert!(hit.is_none(), "the map's path touches the plate: {hit:?}");
}

/// The raised-floor test under the capture's default depth and pose noise (1-3 cm at the
/// ranges of the corridor): the 2.5 cm plate is still found from the mean of its floor
/// points, and no column of the open floor is raised.
#[test]
fn a_noisy_scan_finds_the_plate_and_raises_no_open_floor() {
    let scene = corridor_with_a_floor_plate();
    let data = InMemoryData::capture(
        Arc::new(scene),
        "corridor with a plate, noisy",
        &CaptureConfig {
            frames: 120,
            width: 160,
            height: 120,
            ..CaptureConfig::default()
        },
        &usanet::progress::Silent,
    )
    .unwrap();
    let observed = ObservedSpace::from_data(&data, ObservedSpaceConfig::default()).unwrap();
    let r = usanet::plan::RaisedFloorConfig::default();
    let raised = observed.raised_columns(r.min_rise_m, r.min_points, r.sigmas, r.window_m);
    let plate = observed.index_at(Vec2::new(3.0, 1.3)).unwrap();
    assert!(raised[plate], "the plate's column is not a raised floor");
    // Open floor: 0.3 m or more from the walls and from the plate (x 2.8-3.2, y 1.1-1.5).
    let mut open = 0;
    for (i, &is_raised) in raised.iter().enumerate() {
        let p = observed.cell_center(i);
        let from_walls = p.x.min(6.0 - p.x).min(p.y).min(2.6 - p.y);
        let dx = (2.8 - p.x).max(p.x - 3.2).max(0.0);
        let dy = (1.1 - p.y).max(p.y - 1.5).max(0.0);
        if from_walls >= 0.3 && dx.hypot(dy) >= 0.3 {
            open += 1;
            assert!(!is_raised, "open floor at {p:?} counts as raised");
        }
    }
    assert!(open > 1000, "{open} open-floor columns");
}
