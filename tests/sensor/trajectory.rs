//! Scan trajectories visit every room and never collide (checked with rapier).

use usanet::math::Vec3;
use usanet::physics::{PhysicsScene, RobotConfig};
use usanet::scene::Scene;
use usanet::sensor::{ScanConfig, scan_trajectory};

/// The boxes of [`two_rooms`].
pub fn two_rooms_boxes() -> Vec<(&'static str, Vec3, Vec3)> {
    vec![
        (
            "floor",
            Vec3::new(-0.1, -0.1, -0.1),
            Vec3::new(8.1, 4.1, 0.0),
        ),
        ("wall", Vec3::new(-0.1, -0.1, 0.0), Vec3::new(8.1, 0.0, 2.5)),
        ("wall", Vec3::new(-0.1, 4.0, 0.0), Vec3::new(8.1, 4.1, 2.5)),
        ("wall", Vec3::new(-0.1, 0.0, 0.0), Vec3::new(0.0, 4.0, 2.5)),
        ("wall", Vec3::new(8.0, 0.0, 0.0), Vec3::new(8.1, 4.0, 2.5)),
        ("wall", Vec3::new(3.95, 0.0, 0.0), Vec3::new(4.05, 1.5, 2.5)),
        ("wall", Vec3::new(3.95, 2.5, 0.0), Vec3::new(4.05, 4.0, 2.5)),
        ("table", Vec3::new(5.5, 1.5, 0.0), Vec3::new(6.5, 2.5, 0.75)),
    ]
}

/// Two 4 m x 4 m rooms side by side (x in [0,8], y in [0,4]) joined by a 1 m door at
/// x = 4, y in [1.5, 2.5]; 2.5 m walls, 0.1 m thick; a box table in the right room.
pub fn two_rooms() -> Scene {
    crate::common::scene_of_boxes(&two_rooms_boxes())
}

#[test]
fn scan_visits_both_rooms_without_collisions() {
    let scene = two_rooms();
    let physics = PhysicsScene::new(&scene, RobotConfig::default()).unwrap();
    let scan = scan_trajectory(&physics, 100, &ScanConfig::default()).unwrap();
    assert!(scan.poses.len() >= 100);
    let left = scan.poses.iter().filter(|p| p.x < 3.9).count();
    let right = scan.poses.iter().filter(|p| p.x > 4.1).count();
    assert!(
        left > 10 && right > 10,
        "both rooms visited: {left} / {right}"
    );
    for p in &scan.poses {
        assert!(!physics.collides_at(*p).unwrap(), "pose {p:?} collides");
        assert!(
            p.x > 0.0 && p.x < 8.0 && p.y > 0.0 && p.y < 4.0,
            "inside the building: {p:?}"
        );
    }
    for w in scan.poses.windows(2) {
        let hit = physics
            .first_collision_along(&[[w[0].x, w[0].y], [w[1].x, w[1].y]])
            .unwrap();
        assert!(hit.is_none(), "motion {:?} -> {:?} collides", w[0], w[1]);
    }
    // Full turns: at some viewpoint, headings cover the circle.
    let headings: Vec<f32> = scan.poses.iter().map(|p| p.yaw).collect();
    assert!(headings.iter().any(|&y| y > 2.5) && headings.iter().any(|&y| y < -2.5));
    // The free-space grid excludes the outside and the table.
    let table = scan
        .free_space
        .cell_at(usanet::math::Vec2::new(6.0, 2.0))
        .unwrap();
    assert!(!scan.free_space.is_free(table));
    assert!(scan.viewpoints.len() >= 2);
}

#[test]
fn scan_is_deterministic_by_seed_and_refines_for_more_frames() {
    let physics = PhysicsScene::new(&two_rooms(), RobotConfig::default()).unwrap();
    let a = scan_trajectory(&physics, 50, &ScanConfig::default()).unwrap();
    let b = scan_trajectory(&physics, 50, &ScanConfig::default()).unwrap();
    assert_eq!(a.poses, b.poses);
    let other = ScanConfig {
        seed: 9,
        ..ScanConfig::default()
    };
    let c = scan_trajectory(&physics, 50, &other).unwrap();
    assert_ne!(a.poses, c.poses, "the seed changes the start headings");
    let many = scan_trajectory(&physics, 2000, &ScanConfig::default()).unwrap();
    assert!(many.poses.len() >= 2000);
    let bad = ScanConfig {
        cell_m: 0.0,
        ..ScanConfig::default()
    };
    assert!(scan_trajectory(&physics, 10, &bad).is_err());
}
