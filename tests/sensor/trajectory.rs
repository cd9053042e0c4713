//! Scan trajectories visit every room and never collide (checked with rapier).

use usanet::math::Vec3;
use usanet::physics::{PhysicsScene, RobotConfig, RobotPose};
use usanet::scene::Scene;
use usanet::sensor::{ScanConfig, free_space_grid, scan_trajectory};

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

/// The rooms of [`two_rooms`] with the door `width_m` wide (centred on y = 2, halfway between
/// two 10 cm cell centres of the scan's grid, which starts at the floor's corner y = -0.1)
/// and a tall 0.7 m x 0.7 m x 1.8 m fridge in the far corner of the right room.
fn rooms_with_fridge_behind(width_m: f32) -> Scene {
    let (a, b) = (2.0 - 0.5 * width_m, 2.0 + 0.5 * width_m);
    let mut boxes: Vec<_> = two_rooms_boxes()
        .into_iter()
        .filter(|(name, lo, _)| !(*name == "wall" && lo.x == 3.95))
        .collect();
    boxes.extend([
        ("wall", Vec3::new(3.95, 0.0, 0.0), Vec3::new(4.05, a, 2.5)),
        ("wall", Vec3::new(3.95, b, 0.0), Vec3::new(4.05, 4.0, 2.5)),
        ("fridge", Vec3::new(7.3, 3.3, 0.0), Vec3::new(8.0, 4.0, 1.8)),
    ]);
    crate::common::scene_of_boxes(&boxes)
}

#[test]
fn scan_enters_a_room_behind_a_door_narrower_than_its_cells_resolve() {
    // 0.66 m: the robot (0.56 m across) fits with 5 cm to spare on each side, but the 10 cm
    // cell centres nearest the door's centre line lie 5 cm off it, where the thin margin's
    // robot (0.29 m) touches a door post: the scan's 10 cm grids do not connect the rooms.
    let scene = rooms_with_fridge_behind(0.66);
    let physics = PhysicsScene::new(&scene, RobotConfig::default()).unwrap();
    let config = ScanConfig::default();
    for margin_m in [config.margin_m, 0.2 * config.margin_m] {
        let grid = free_space_grid(&physics, config.cell_m, margin_m).unwrap();
        let right = (0..grid.data.len())
            .filter(|&i| grid.cell_center(grid.cell_of_index(i)).x > 4.1 && !grid.data[i])
            .count();
        assert_eq!(
            right, 0,
            "margin {margin_m}: the 10 cm grid already reaches the right room, the scene tests nothing"
        );
    }
    let scan = scan_trajectory(&physics, 100, &config).unwrap();
    let right = scan.poses.iter().filter(|p| p.x > 4.1).count();
    assert!(right > 10, "the right room is scanned: {right} poses there");
    // Ground truth: every pose and motion is free in rapier, and the scan comes within a
    // viewpoint spacing of the fridge's surface (its front, 1.8 m tall, in the far corner).
    for p in &scan.poses {
        assert!(!physics.collides_at(*p).unwrap(), "pose {p:?} collides");
    }
    for w in scan.poses.windows(2) {
        let hit = physics
            .first_collision_along(&[[w[0].x, w[0].y], [w[1].x, w[1].y]])
            .unwrap();
        assert!(hit.is_none(), "motion {:?} -> {:?} collides", w[0], w[1]);
    }
    let to_fridge = |p: &RobotPose| {
        let dx = (7.3 - p.x).max(p.x - 8.0).max(0.0);
        let dy = (3.3 - p.y).max(p.y - 4.0).max(0.0);
        dx.hypot(dy)
    };
    let nearest = scan
        .poses
        .iter()
        .map(to_fridge)
        .fold(f32::INFINITY, f32::min);
    assert!(
        nearest < config.viewpoint_spacing_m,
        "the scan stays {nearest} m from the fridge"
    );
}

#[test]
fn a_door_the_cells_resolve_keeps_the_coarse_scan() {
    // A 1 m door: the 10 cm full-margin grid reaches both rooms, so the scan plans on it as
    // before (10 cm cell centres as viewpoints), not on the fine grid.
    let physics =
        PhysicsScene::new(&rooms_with_fridge_behind(1.0), RobotConfig::default()).unwrap();
    let scan = scan_trajectory(&physics, 50, &ScanConfig::default()).unwrap();
    assert!((scan.free_space.cell_m - 0.1).abs() < 1e-6);
    let coarse = free_space_grid(&physics, 0.1, 0.05).unwrap();
    assert_eq!(scan.free_space.data, coarse.data);
}
