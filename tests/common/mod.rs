//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// `../shared` beside the repository, or `None` (with a message) when it is absent.
pub fn shared_dir() -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared");
    if dir.is_dir() {
        Some(dir)
    } else {
        eprintln!(
            "SKIPPED: ../shared is absent (it holds the real third-party scenes and golden data)"
        );
        None
    }
}

/// A file under `../shared/real-scenes/`, or `None` (with a message) when absent.
pub fn real_scene(rel: &str) -> Option<PathBuf> {
    let path = shared_dir()?.join("real-scenes").join(rel);
    if path.exists() {
        Some(path)
    } else {
        eprintln!("SKIPPED: {} is absent", path.display());
        None
    }
}

/// The habitat-sim test assets folder.
pub fn habitat_assets() -> Option<PathBuf> {
    real_scene("habitat-sim/data/test_assets")
}

/// Asserts two vectors are equal within `tol`.
#[track_caller]
pub fn assert_close(a: usanet::math::Vec3, b: usanet::math::Vec3, tol: f32) {
    assert!(
        (a - b).abs().max_element() <= tol,
        "{a:?} != {b:?} (tol {tol})"
    );
}

/// A scene of closed axis-aligned boxes `(label, min, max)`, instance ids from 1 in order.
pub fn scene_of_boxes(
    boxes: &[(&str, usanet::math::Vec3, usanet::math::Vec3)],
) -> usanet::scene::Scene {
    let objects = boxes
        .iter()
        .enumerate()
        .map(|(i, (label, lo, hi))| usanet::scene::SceneObject {
            name: format!("{label}_{}", i + 1),
            label: (*label).into(),
            instance_id: i as u32 + 1,
            meshes: vec![crate::scene::ground_truth::box_mesh(*lo, *hi)],
            ..Default::default()
        })
        .collect();
    usanet::scene::Scene::from_objects(objects)
}
