//! The planners' field interface on a small trained map: `DifferentiableField` delegates to
//! the map's autodiff queries, and the gradient planner optimises through the network.

use usanet::embed::{Embedder, HashedConfig};
use usanet::map::{MapConfig, TrainedMap, Trainer};
use usanet::math::{Vec2, Vec3};
use usanet::plan::{
    DifferentiableField, GradientPlanner, GradientPlannerConfig, PlannedPath, SceneField,
};

fn hashed() -> Box<dyn Embedder> {
    Box::new(
        HashedConfig {
            dim: 16,
            ..HashedConfig::default()
        }
        .init()
        .unwrap(),
    )
}

/// A 4 m x 3 m room with a table, a few noise-free frames, 30 training steps.
fn small_map(dir: &std::path::Path) -> TrainedMap {
    let scene = crate::common::scene_of_boxes(&[
        (
            "floor",
            Vec3::new(-0.1, -0.1, -0.1),
            Vec3::new(4.1, 3.1, 0.0),
        ),
        ("wall", Vec3::new(-0.1, -0.1, 0.0), Vec3::new(4.1, 0.0, 2.0)),
        ("wall", Vec3::new(-0.1, 3.0, 0.0), Vec3::new(4.1, 3.1, 2.0)),
        ("table", Vec3::new(2.8, 1.8, 0.0), Vec3::new(3.6, 2.6, 0.75)),
    ]);
    let data = crate::common::ring_frames(&scene, &[(1.5, 1.5)]);
    let config = MapConfig {
        hidden_width: 32,
        layers: 2,
        embedding_dim: 16,
        samples_per_batch: 256,
        contrastive_samples: 32,
        frames_per_batch: 2,
        points_per_frame: 256,
        checkpoint_every: 0,
        ..MapConfig::default()
    };
    let mut t = Trainer::new(config, &data, hashed().as_ref()).unwrap();
    t.train(&data, 30, &usanet::progress::Silent, Some(dir))
        .unwrap();
    TrainedMap::load(dir, hashed()).unwrap()
}

#[test]
fn trained_map_field_delegates_and_the_gradient_planner_optimises_through_it() {
    let dir = tempfile::tempdir().unwrap();
    let map = small_map(dir.path());
    let pts: Vec<Vec3> = (0..10)
        .map(|i| Vec3::new(0.5 + 0.3 * i as f32, 1.0, 0.6))
        .collect();
    let (v, g) = DifferentiableField::sdf_and_gradient(&map, &pts).unwrap();
    let direct = SceneField::sdf(&map, &pts).unwrap();
    for (a, b) in v.iter().zip(&direct) {
        assert!((a - b).abs() <= 1e-5 * (1.0 + b.abs()), "{a} vs {b}");
    }
    assert_eq!(g.len(), pts.len());
    let (s, _) = DifferentiableField::similarity_and_gradient(&map, &pts, "table").unwrap();
    let direct = map.try_similarity(&pts, "table").unwrap();
    for (a, b) in s.iter().zip(&direct) {
        assert!((a - b).abs() <= 1e-5, "{a} vs {b}");
    }
    // A zig-zag between fixed ends straightens through the network's field.
    let planner = GradientPlanner::new(
        &map,
        Vec2::new(-0.1, -0.1),
        Vec2::new(4.1, 3.1),
        0.0,
        GradientPlannerConfig {
            max_steps: 100,
            revert_colliding_waypoints: false,
            ..GradientPlannerConfig::default()
        },
    )
    .unwrap();
    let waypoints: Vec<Vec2> = (0..=10)
        .map(|i| Vec2::new(0.8 + 0.2 * i as f32, if i % 2 == 1 { 1.3 } else { 1.1 }))
        .collect();
    let initial = PlannedPath {
        goal: *waypoints.last().unwrap(),
        waypoints: waypoints.clone(),
    };
    let plan = planner.optimise(initial, true, None).unwrap();
    assert_eq!(plan.path.waypoints[0], waypoints[0]);
    assert_eq!(plan.path.waypoints.last(), waypoints.last());
    let first = plan.losses.first().unwrap().total;
    let best = plan
        .losses
        .iter()
        .map(|l| l.total)
        .fold(f32::INFINITY, f32::min);
    assert!(best < first, "loss {first} -> {best}");
    assert!(plan.path.length_m() < plan.initial.length_m());
}

/// A 6 m x 4 m room with a bed in one corner and a refrigerator in the other, scanned
/// noise-free from three places.
fn bed_and_fridge_room() -> usanet::scene::Scene {
    crate::common::scene_of_boxes(&[
        (
            "floor",
            Vec3::new(-0.1, -0.1, -0.1),
            Vec3::new(6.1, 4.1, 0.0),
        ),
        ("wall", Vec3::new(-0.1, -0.1, 0.0), Vec3::new(6.1, 0.0, 2.5)),
        ("wall", Vec3::new(-0.1, 4.0, 0.0), Vec3::new(6.1, 4.1, 2.5)),
        ("wall", Vec3::new(-0.1, 0.0, 0.0), Vec3::new(0.0, 4.0, 2.5)),
        ("wall", Vec3::new(6.0, 0.0, 0.0), Vec3::new(6.1, 4.0, 2.5)),
        ("bed", Vec3::new(0.1, 0.1, 0.0), Vec3::new(2.1, 1.7, 0.6)),
        (
            "refrigerator",
            Vec3::new(5.2, 3.2, 0.0),
            Vec3::new(5.9, 3.9, 1.8),
        ),
    ])
}

#[test]
fn a_paraphrase_goal_on_a_trained_map_ends_at_the_bed() {
    use usanet::plan::{Goal, GridPlanner, GridPlannerConfig, Planner};
    let Some(minilm) = crate::embed::support::minilm() else {
        return;
    };
    let scene = bed_and_fridge_room();
    let data = crate::common::ring_frames(&scene, &[(3.0, 2.0), (1.5, 2.8), (4.3, 1.2)]);
    let config = MapConfig {
        hidden_width: 64,
        layers: 3,
        checkpoint_every: 0,
        ..MapConfig::default()
    };
    let dir = tempfile::tempdir().unwrap();
    let mut t = Trainer::new(config, &data, minilm).unwrap();
    t.train(&data, 400, &usanet::progress::Silent, Some(dir.path()))
        .unwrap();
    let encoder = usanet::embed::EncoderConfig::MiniLm(usanet::embed::MiniLmConfig::default())
        .init_cached()
        .unwrap();
    let map = TrainedMap::load(dir.path(), Box::new(encoder)).unwrap();
    let observed = map.observed().expect("the map records its scan").clone();
    let (lo, hi) = observed.bounds();
    let planner =
        GridPlanner::new(&map, lo, hi, observed.floor_z, GridPlannerConfig::default()).unwrap();
    let bed = usanet::scene::GroundTruth::new(&usanet::scene::Scene::from_objects(
        scene
            .objects
            .iter()
            .filter(|o| o.label == "bed")
            .cloned()
            .collect(),
    ))
    .unwrap();
    let start = Vec2::new(4.0, 2.0);
    for query in ["a place to take a nap", "the bed"] {
        let path = planner.plan(start, &Goal::Query(query.into())).unwrap();
        let end = *path.waypoints.last().unwrap();
        let d = [0.3f32, 0.6]
            .iter()
            .map(|h| bed.distance(Vec3::new(end.x, end.y, *h)).distance_m())
            .fold(f32::INFINITY, f32::min);
        assert!(d < 1.0, "{query:?} ends {d:.2} m from the bed at {end:?}");
    }
}
