//! The rapier world and robot collision queries against known geometry.

use usanet::math::Vec3;
use usanet::physics::{FLOOR_COLLIDER_ID, PhysicsScene, RobotConfig, RobotPose};
use usanet::scene::{Mesh, Scene, SceneObject};

use crate::scene::ground_truth::box_mesh;

/// Floor quad at z = 0 (id 1), a 1 m box at x in [2,3], y in [-0.5,0.5] (id 2), a 1 cm rug
/// (id 3) and a 5 cm step (id 4).
fn room() -> Scene {
    let obj = |id: u32, label: &str, mesh: Mesh| SceneObject {
        name: format!("{label}_{id}"),
        label: label.into(),
        instance_id: id,
        meshes: vec![mesh],
        ..Default::default()
    };
    let floor = Mesh::new(
        vec![
            Vec3::new(-10.0, -10.0, 0.0),
            Vec3::new(10.0, -10.0, 0.0),
            Vec3::new(10.0, 10.0, 0.0),
            Vec3::new(-10.0, 10.0, 0.0),
        ],
        vec![[0, 1, 2], [0, 2, 3]],
    );
    Scene::from_objects(vec![
        obj(1, "floor", floor),
        obj(
            2,
            "box",
            box_mesh(Vec3::new(2.0, -0.5, 0.0), Vec3::new(3.0, 0.5, 1.0)),
        ),
        obj(
            3,
            "rug",
            box_mesh(Vec3::new(-3.0, -1.0, 0.0), Vec3::new(-1.0, 1.0, 0.01)),
        ),
        obj(
            4,
            "step",
            box_mesh(Vec3::new(-3.0, 3.0, 0.0), Vec3::new(-1.0, 4.0, 0.05)),
        ),
    ])
}

#[test]
fn collision_at_pose_matches_geometry() {
    let physics = PhysicsScene::new(&room(), RobotConfig::cylinder(0.28)).unwrap();
    assert_eq!(physics.floor_z(), 0.0);
    let at = |x: f32, y: f32| physics.contacts_at(RobotPose::new(x, y, 0.0)).unwrap();
    assert!(at(1.0, 0.0).is_empty(), "free space, standing on the floor");
    assert_eq!(
        at(1.75, 0.0)
            .iter()
            .map(|c| c.instance_id)
            .collect::<Vec<_>>(),
        vec![2]
    );
    assert!(at(1.71, 0.0).is_empty(), "0.29 m from the box face");
    assert!(!at(1.73, 0.0).is_empty(), "0.27 m from the box face");
    assert!(
        at(-2.0, 0.0).is_empty(),
        "a 1 cm rug is below the ground clearance"
    );
    assert_eq!(
        at(-2.0, 3.5)
            .iter()
            .map(|c| c.instance_id)
            .collect::<Vec<_>>(),
        vec![4]
    );
    assert!(
        physics
            .collides_at(RobotPose::new(f32::NAN, 0.0, 0.0))
            .is_err()
    );
    assert_ne!(FLOOR_COLLIDER_ID, 2);
}

#[test]
fn swept_path_finds_the_first_contact() {
    let physics = PhysicsScene::new(&room(), RobotConfig::cylinder(0.28)).unwrap();
    let hit = physics
        .first_collision_along(&[[0.0, 0.0], [4.0, 0.0]])
        .unwrap()
        .unwrap();
    assert_eq!(hit.segment, 0);
    assert_eq!(hit.instance_id, 2);
    assert!(
        (hit.distance_m - 1.72).abs() < 2e-3,
        "contact at x = 2 - r: {hit:?}"
    );
    // Around the box: free.
    assert!(
        physics
            .first_collision_along(&[[0.0, 0.0], [0.0, 1.5], [4.0, 1.5]])
            .unwrap()
            .is_none()
    );
    // A fast pass through a thin gap that point sampling at 0.5 m would miss: the box is 1 m
    // deep, so a path grazing its corner (sample points both outside) must still collide.
    let graze = physics
        .first_collision_along(&[[1.5, 0.9], [3.5, 0.6]])
        .unwrap();
    assert!(
        graze.is_some(),
        "segment passes within 0.28 m of the box's top edge"
    );
    // Second segment: distance accumulates.
    let hit = physics
        .first_collision_along(&[[0.0, 1.5], [1.0, 1.5], [1.0, -1.5], [4.0, -0.3]])
        .unwrap()
        .unwrap();
    assert_eq!(hit.segment, 2);
    assert!(hit.distance_m > 4.0);
    assert!(
        physics
            .first_collision_along(&[[0.0, f32::INFINITY]])
            .is_err()
    );
    assert!(physics.first_collision_along(&[]).unwrap().is_none());
}

#[test]
fn turning_a_box_robot_in_place_is_swept() {
    let physics = PhysicsScene::new(&room(), RobotConfig::stretch_box()).unwrap();
    // Facing the box with the front 0.049 m away: free at yaw 0 and at yaw -90 degrees...
    assert!(!physics.collides_at(RobotPose::new(1.78, 0.0, 0.0)).unwrap());
    assert!(
        !physics
            .collides_at(RobotPose::new(1.78, 0.0, -std::f32::consts::FRAC_PI_2))
            .unwrap()
    );
    // ...but at 45 degrees the corner (0.236 m from the centre) reaches x = 2.016.
    assert!(
        physics
            .collides_at(RobotPose::new(1.78, 0.0, -std::f32::consts::FRAC_PI_4))
            .unwrap()
    );
    let hit = physics
        .first_collision_along(&[[1.0, 0.0], [1.78, 0.0], [1.78, -1.0]])
        .unwrap()
        .unwrap();
    assert_eq!(hit.segment, 1, "{hit:?}");
    assert!((hit.distance_m - 0.78).abs() < 1e-3);
    assert!(hit.pose.yaw < 0.0 && hit.pose.yaw > -std::f32::consts::FRAC_PI_2);
    // The same path for a cylinder robot of the box's half-width is free.
    let thin = PhysicsScene::new(&room(), RobotConfig::cylinder(0.17)).unwrap();
    assert!(
        thin.first_collision_along(&[[1.0, 0.0], [1.78, 0.0], [1.78, -1.0]])
            .unwrap()
            .is_none()
    );
}

#[test]
fn clearance_is_the_horizontal_gap() {
    let physics = PhysicsScene::new(&room(), RobotConfig::cylinder(0.28)).unwrap();
    let c = physics.clearance(1.0, 0.0, 2.0).unwrap();
    assert!(
        (c - 0.72).abs() < 2e-3,
        "1.0 m to the face minus the radius: {c}"
    );
    assert_eq!(
        physics.clearance(2.5, 0.0, 2.0).unwrap(),
        0.0,
        "inside the box"
    );
    assert_eq!(
        physics.clearance(6.0, 6.0, 0.5).unwrap(),
        0.5,
        "nothing within 0.5 m"
    );
    let boxy = PhysicsScene::new(&room(), RobotConfig::stretch_box()).unwrap();
    let c = boxy.clearance(1.0, 0.0, 2.0).unwrap();
    assert!((c - (1.0 - 0.171)).abs() < 2e-3, "{c}");
}

#[test]
fn invalid_robot_config_is_an_error() {
    let bad = RobotConfig {
        height_m: f32::NAN,
        ..RobotConfig::default()
    };
    assert!(PhysicsScene::new(&room(), bad).is_err());
    let bad = RobotConfig::cylinder(-0.1);
    assert!(PhysicsScene::new(&room(), bad).is_err());
    // Config round trip through TOML with documented defaults.
    let text = toml::to_string(&RobotConfig::stretch_box()).unwrap();
    let back: RobotConfig = toml::from_str(&text).unwrap();
    assert_eq!(back, RobotConfig::stretch_box());
    let defaults: RobotConfig = toml::from_str("").unwrap();
    assert_eq!(defaults, RobotConfig::default());
}
