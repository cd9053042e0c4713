//! The evaluation harness: collision sweeps against known obstacles, and a whole run on the
//! exact field of a box scene.

use usanet::eval::{HarnessConfig, HarnessInputs, path_collisions, run_harness};
use usanet::math::{Vec2, Vec3};
use usanet::physics::{PhysicsScene, RobotConfig};
use usanet::plan::{GradientPlannerConfig, GroundTruthField};
use usanet::sensor::free_space_grid;

use crate::sensor::trajectory::two_rooms;

#[test]
fn collision_sweep_counts_known_obstacles() {
    // Floor, and two posts 0.2 m wide on the x axis at x in [2, 2.2] and [4, 4.2].
    let scene = crate::common::scene_of_boxes(&[
        (
            "floor",
            Vec3::new(-1.0, -2.0, -0.1),
            Vec3::new(7.0, 2.0, 0.0),
        ),
        ("post", Vec3::new(2.0, -0.1, 0.0), Vec3::new(2.2, 0.1, 1.0)),
        ("post", Vec3::new(4.0, -0.1, 0.0), Vec3::new(4.2, 0.1, 1.0)),
    ]);
    let physics = PhysicsScene::new(&scene, RobotConfig::cylinder(0.28)).unwrap();
    let straight = [Vec2::new(0.0, 0.0), Vec2::new(6.0, 0.0)];
    let c = path_collisions(&physics, &straight, 0.1).unwrap();
    assert_eq!(c.collisions, 2);
    // First contact when the robot's edge reaches the post: 2.0 - 0.28 = 1.72 m.
    let first = c.first_contact_m.unwrap();
    assert!((first - 1.72).abs() < 0.01, "first contact at {first}");
    assert!((c.length_m - 6.0).abs() < 1e-4);
    // 0.4 m beside the posts' side (radius 0.28 + 0.1 half width < 0.4): free.
    let beside = [Vec2::new(0.0, 0.4), Vec2::new(6.0, 0.4)];
    assert_eq!(
        path_collisions(&physics, &beside, 0.1).unwrap().collisions,
        0
    );
    // 0.35 m beside: the 0.28 m robot overlaps the post by 0.03 m: one collision per post.
    let grazing = [Vec2::new(0.0, 0.35), Vec2::new(3.0, 0.35)];
    assert_eq!(
        path_collisions(&physics, &grazing, 0.1).unwrap().collisions,
        1
    );
    assert!(path_collisions(&physics, &straight, 0.0).is_err());
}

#[test]
fn harness_on_the_exact_field_of_two_rooms() {
    let scene = two_rooms();
    let field = GroundTruthField::new(&scene).unwrap();
    let physics = PhysicsScene::new(&scene, RobotConfig::default()).unwrap();
    // The baseline gets the exact free space (a perfect point cloud) at 10 cm.
    let baseline = free_space_grid(&physics, 0.1, 0.05).unwrap();
    let config = HarnessConfig {
        pairs: 6,
        starts_per_query: 2,
        seed: 3,
        gradient: GradientPlannerConfig {
            max_steps: 200,
            ..GradientPlannerConfig::default()
        },
        ..HarnessConfig::default()
    };
    let inputs = HarnessInputs {
        scene_name: "two_rooms".into(),
        scene: &scene,
        map: &field,
        baseline_grid: &baseline,
    };
    let report = run_harness(&inputs, &config, false).unwrap();
    let names: Vec<&str> = report.planners.iter().map(|r| r.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "baseline 10 cm",
            "grid 10 cm",
            "grid 20 cm",
            "grid 30 cm",
            "grid 40 cm",
            "gradient"
        ]
    );
    assert_eq!(report.pairs.len(), 6);
    // One query per object label: "the table".
    assert_eq!(report.queries.len(), 2);
    assert!(report.queries.iter().all(|q| q.query == "the table"));
    for pair in &report.pairs {
        let (s, g) = (Vec2::from(pair.start), Vec2::from(pair.goal));
        assert!((g - s).length() > 0.1 * (8.2f32.hypot(4.2)));
        // Nothing beats the straight line to where the path ends (a goal may snap to a free
        // cell), and the end is within the snapping distance of the goal.
        for p in pair.plans.iter().filter(|p| p.length_m.is_some()) {
            let end = *p.waypoints.last().unwrap();
            assert!(p.length_m.unwrap() >= (end - s).length() - 1e-4);
            assert!((end - g).length() <= config.snap_m + 1e-4);
        }
    }
    for r in &report.planners {
        if let Some(l) = r.length_ratio {
            assert!(l >= 1.0, "{}: {l}", r.name);
        }
    }
    let grid10 = report.row("grid 10 cm").unwrap();
    let gradient = report.row("gradient").unwrap();
    for r in [grid10, gradient] {
        assert_eq!(r.collision_rate, 0.0, "{} collides", r.name);
        assert_eq!(r.failed_plans, 0, "{}", r.name);
        assert_eq!(r.success, Some(1.0), "{}", r.name);
        assert!(r.spl.unwrap() > 0.5, "{}: spl {:?}", r.name, r.spl);
    }
    assert!(gradient.length_ratio.unwrap() <= grid10.length_ratio.unwrap() + 1e-6);
    assert_eq!(report.row("baseline 10 cm").unwrap().success, None);
    // Files.
    let dir = tempfile::tempdir().unwrap();
    let files = report.write_to(dir.path()).unwrap();
    for name in ["report.md", "report.json", "pairs.png", "query_0.png"] {
        assert!(
            files.iter().any(|f| f.ends_with(name)),
            "{name} in {files:?}"
        );
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("report.json")).unwrap())
            .unwrap();
    for key in [
        "length_ratio",
        "semantic_ratio",
        "failed_plans",
        "collision_rate",
        "collisions_per_m",
        "success",
        "spl",
        "plan_time_s",
    ] {
        assert!(json["planners"][0].get(key).is_some(), "{key}");
    }
    let md = report.markdown();
    assert!(
        md.contains("Table I") && md.contains("| gradient |"),
        "{md}"
    );
}
