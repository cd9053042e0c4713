//! Instance and room goals on a map ("the lamp next to the bed", "the lamp in the bedroom",
//! "go to the kitchen"): a field whose surface embeddings classify each object as its label,
//! the way a trained map's do, with a map vocabulary and goal resolver over those labels; the
//! grid planner must end by the right lamp of two, and inside the asked-for room.

use usanet::embed::{Embedder, Hashed, HashedConfig};
use usanet::language::{GoalCandidate, GoalResolver, ResolverConfig};
use usanet::map::Vocabulary;
use usanet::math::{Vec2, Vec3};
use usanet::physics::{PhysicsScene, RobotConfig};
use usanet::plan::{
    Goal, GridPlanner, GridPlannerConfig, GroundTruthField, PlanError, Planner, SceneField,
};
use usanet::scene::{GroundTruth, Scene, SceneRoom};

use crate::sensor::trajectory::two_rooms_boxes;

/// The labels the field knows, in vocabulary order (`wall` stands for everything structural).
const LABELS: [&str; 5] = ["bed", "lamp", "kitchen counter", "table", "wall"];

/// [`two_rooms_boxes`] as a bedroom (left, x in [0, 4]) with a bed and a lamp beside it, and
/// a kitchen (right) with its table, a counter along the far wall and a second lamp by the
/// counter; the rooms are known (`bedroom`, `kitchen`).
pub(crate) fn bedroom_and_kitchen() -> Scene {
    let mut boxes = two_rooms_boxes();
    boxes.push(("bed", Vec3::new(0.5, 0.5, 0.0), Vec3::new(2.0, 2.5, 0.5)));
    boxes.push(("lamp", Vec3::new(0.3, 2.9, 0.0), Vec3::new(0.6, 3.2, 1.2)));
    boxes.push((
        "kitchen counter",
        Vec3::new(7.3, 0.5, 0.0),
        Vec3::new(7.9, 2.6, 0.9),
    ));
    boxes.push(("lamp", Vec3::new(6.9, 3.5, 0.0), Vec3::new(7.2, 3.8, 1.2)));
    let mut scene = crate::common::scene_of_boxes(&boxes);
    scene.rooms = vec![
        SceneRoom {
            name: "bedroom".into(),
            min: Vec2::new(0.0, 0.0),
            max: Vec2::new(4.0, 4.0),
        },
        SceneRoom {
            name: "kitchen".into(),
            min: Vec2::new(4.0, 0.0),
            max: Vec2::new(8.0, 4.0),
        },
    ];
    scene
}

/// The exact SDF; at each point a one-hot embedding of the label of the object within 0.15 m
/// (floor and walls: `wall`); queries embedded by the weight-free hashed encoder and decoded
/// through a vocabulary and resolver over [`LABELS`].
struct ClassifiedField {
    exact: GroundTruthField,
    objects: Vec<(usize, GroundTruth)>,
    encoder: Hashed,
    vocabulary: Vocabulary,
}

impl ClassifiedField {
    fn new(scene: &Scene) -> Self {
        let encoder = HashedConfig::default().init().unwrap();
        let objects = scene
            .objects
            .iter()
            .map(|o| {
                let k = LABELS.iter().position(|l| *l == o.label).unwrap_or(4);
                (k, GroundTruth::of_objects([o]).unwrap())
            })
            .collect();
        let candidates: Vec<GoalCandidate> =
            LABELS[..4].iter().map(|l| GoalCandidate::new(*l)).collect();
        let resolver = GoalResolver::new(&candidates, &encoder, ResolverConfig::default()).unwrap();
        let vocabulary = Vocabulary {
            labels: LABELS.iter().map(|l| l.to_string()).collect(),
            vectors: (0..LABELS.len())
                .map(|k| (0..LABELS.len()).map(|j| f32::from(j == k)).collect())
                .collect(),
            keys: LABELS.iter().map(|l| encoder.embed(l).unwrap()).collect(),
            resolver: Some(std::sync::Arc::new(resolver)),
        };
        Self {
            exact: GroundTruthField::new(scene).unwrap(),
            objects,
            encoder,
            vocabulary,
        }
    }

    fn label_at(&self, p: Vec3) -> usize {
        self.objects
            .iter()
            .map(|(k, t)| (t.distance(p).distance_m(), *k))
            .filter(|(d, _)| *d < 0.15)
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map_or(4, |(_, k)| k)
    }
}

impl SceneField for ClassifiedField {
    fn sdf(&self, points: &[Vec3]) -> Result<Vec<f32>, PlanError> {
        self.exact.sdf(points)
    }

    fn similarity(&self, points: &[Vec3], _query: &str) -> Result<Vec<f32>, PlanError> {
        Ok(vec![0.0; points.len()])
    }

    fn embeddings(&self, points: &[Vec3]) -> Option<Result<Vec<f32>, PlanError>> {
        Some(Ok(points
            .iter()
            .flat_map(|p| {
                let k = self.label_at(*p);
                (0..LABELS.len()).map(move |j| f32::from(j == k))
            })
            .collect()))
    }

    fn query_embedding(&self, query: &str) -> Option<Result<Vec<f32>, PlanError>> {
        Some(Ok(self.encoder.embed(query).unwrap()))
    }

    fn vocabulary(&self) -> Option<Result<Vocabulary, PlanError>> {
        Some(Ok(self.vocabulary.clone()))
    }
}

#[test]
fn instance_and_room_goals_end_by_the_right_object_and_inside_the_room() {
    let scene = bedroom_and_kitchen();
    let field = ClassifiedField::new(&scene);
    let physics = PhysicsScene::new(&scene, RobotConfig::default()).unwrap();
    let planner = GridPlanner::new(
        &field,
        Vec2::new(-0.1, -0.1),
        Vec2::new(8.1, 4.1),
        0.0,
        GridPlannerConfig::default(),
    )
    .unwrap();
    let lamps: Vec<GroundTruth> = scene
        .objects
        .iter()
        .filter(|o| o.label == "lamp")
        .map(|o| GroundTruth::of_objects([o]).unwrap())
        .collect();
    let to_lamp =
        |end: Vec2, k: usize| lamps[k].distance(Vec3::new(end.x, end.y, 0.5)).distance_m();
    // From the middle of each room, so that the nearest lamp is never the answer by luck.
    for start in [Vec2::new(3.0, 1.0), Vec2::new(5.0, 1.0)] {
        for (query, lamp) in [
            ("the lamp next to the bed", 0),
            ("go to the lamp beside the kitchen counter", 1),
            ("the lamp in the bedroom", 0),
            ("take me to the lamp in the kitchen", 1),
        ] {
            let path = planner.plan(start, &Goal::Query(query.into())).unwrap();
            let end = *path.waypoints.last().unwrap();
            assert!(
                to_lamp(end, lamp) < 1.0 && to_lamp(end, 1 - lamp) > 1.0,
                "{query} from {start:?}: ends at {end:?}, {} m from lamp {lamp}, {} m from the other",
                to_lamp(end, lamp),
                to_lamp(end, 1 - lamp)
            );
            assert!(
                physics
                    .first_collision_along(&path.as_arrays())
                    .unwrap()
                    .is_none()
            );
        }
        for (query, room) in [("go to the kitchen", 1), ("the bedroom, please", 0)] {
            let path = planner.plan(start, &Goal::Query(query.into())).unwrap();
            let end = *path.waypoints.last().unwrap();
            assert!(
                scene.rooms[room].contains(end),
                "{query} from {start:?}: ends at {end:?}, outside {}",
                scene.rooms[room].name
            );
        }
    }
    // A plain category goal still goes to a lamp (the nearer one).
    let end = *planner
        .plan(Vec2::new(1.0, 3.5), &Goal::Query("the lamp".into()))
        .unwrap()
        .waypoints
        .last()
        .unwrap();
    assert!(to_lamp(end, 0) < 1.0, "{end:?}");
}
