//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// Skips a test with `message`, or fails it when `USANET_REQUIRE_SHARED=1` (CI: the tests on
/// `../shared` must run there).
fn skip(message: String) -> Option<PathBuf> {
    if std::env::var("USANET_REQUIRE_SHARED").is_ok_and(|v| v == "1") {
        panic!("USANET_REQUIRE_SHARED=1 but {message}");
    }
    eprintln!("SKIPPED: {message}");
    None
}

/// `../shared` beside the repository, or `None` (with a message) when it is absent.
pub fn shared_dir() -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared");
    if dir.is_dir() {
        Some(dir)
    } else {
        skip("../shared is absent (it holds the real third-party scenes and golden data)".into())
    }
}

/// A file under `../shared/real-scenes/`, or `None` (with a message) when absent.
pub fn real_scene(rel: &str) -> Option<PathBuf> {
    let path = shared_dir()?.join("real-scenes").join(rel);
    if path.exists() {
        Some(path)
    } else {
        skip(format!("{} is absent", path.display()))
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

/// Noise-free 48x36 training frames of `scene`: from each `(x, y)` at 1.2 m, eight headings
/// 45 degrees apart, pitched 0.4 rad down; back-projected with the true pose.
pub fn ring_frames(
    scene: &usanet::scene::Scene,
    positions: &[(f32, f32)],
) -> usanet::map::InMemoryData {
    use usanet::sensor::{Camera, Intrinsics, Renderer};
    let scene = std::sync::Arc::new(scene.clone());
    let renderer = Renderer::new(scene.clone());
    let intr = Intrinsics::d435(48, 36);
    let mut frames = Vec::new();
    for &(x, y) in positions {
        for k in 0..8 {
            let cam = Camera::from_yaw_pitch(
                intr,
                usanet::math::Vec3::new(x, y, 1.2),
                k as f32 * std::f32::consts::FRAC_PI_4,
                -0.4,
            );
            let f = renderer.render(&cam);
            frames.push(usanet::map::PreparedFrame::from_frame(
                &f,
                &intr,
                &cam.world_from_camera,
            ));
        }
    }
    usanet::map::InMemoryData {
        frames,
        objects: scene
            .objects
            .iter()
            .map(usanet::map::ObjectInfo::from)
            .collect(),
        noise: None,
        source: "test room".into(),
    }
}
