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
