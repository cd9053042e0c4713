//! Our renderer's depth on the third-party webxr garage against Embree's and against the exact
//! ground truth's ray casts, pixel by pixel.
//!
//! The reference (`tests/data/garage-embree/`, made by its `make_reference.py`) is Embree 4's
//! first hit (embreex, one `rtcIntersect1` per pixel) from six true poses of usanet's
//! noise-free scan of the garage, three of them the frames that see most of its floor clutter
//! (issue 34), stored in units of 0.2 mm. Over all 320 frames of that scan the two renderers
//! hit the same pixels and differ by at most 0.5 mm (the dataset's 1 mm quantisation).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::Deserialize;
use usanet::math::{Affine3A, Mat4};
use usanet::scene::{GroundTruth, load_scene};
use usanet::sensor::{Camera, Intrinsics, Renderer};

/// Agreement required on every pixel both hit: 0.5 mm (the reference's 0.1 mm rounding, float32
/// rays) plus 1e-4 of the depth.
const TOLERANCE_M: f32 = 5e-4;
const TOLERANCE_REL: f32 = 1e-4;

#[derive(Deserialize)]
struct Reference {
    scene_sha256: String,
    depth_unit_m: f32,
    frames: Vec<ReferenceFrame>,
}

#[derive(Deserialize)]
struct ReferenceFrame {
    frame: usize,
    depth: String,
    intrinsics: ReferenceIntrinsics,
    /// Row-major 4 x 4.
    world_from_camera: [[f32; 4]; 4],
}

#[derive(Deserialize)]
struct ReferenceIntrinsics {
    fx: f32,
    fy: f32,
    cx: f32,
    cy: f32,
    width: u32,
    height: u32,
}

fn reference_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/garage-embree")
}

fn camera_of(f: &ReferenceFrame) -> Camera {
    let k = &f.intrinsics;
    let intrinsics = Intrinsics::new(k.fx, k.fy, k.cx, k.cy, k.width, k.height).unwrap();
    let world_from_camera =
        Affine3A::from_mat4(Mat4::from_cols_array_2d(&f.world_from_camera).transpose());
    Camera::new(intrinsics, world_from_camera)
}

fn sha256_of(paths: &[&Path]) -> String {
    use sha2::Digest;
    let mut h = sha2::Sha256::new();
    for p in paths {
        h.update(std::fs::read(p).unwrap());
    }
    format!("{:x}", h.finalize())
}

#[test]
fn garage_depth_matches_embree_and_the_exact_ray_casts_on_every_pixel() {
    let Some(gltf) = crate::common::real_scene("webxr-samples/media/gltf/garage/garage.gltf")
    else {
        return;
    };
    let dir = reference_dir();
    let reference: Reference =
        serde_json::from_str(&std::fs::read_to_string(dir.join("frames.json")).unwrap()).unwrap();
    assert_eq!(
        sha256_of(&[&gltf, &gltf.with_extension("bin")]),
        reference.scene_sha256,
        "the garage files differ from the ones the reference was made from"
    );
    let scene = Arc::new(load_scene(&gltf, None).unwrap());
    let renderer = Renderer::new(scene.clone());
    let exact = GroundTruth::new(&scene).unwrap();
    let mut compared = 0usize;
    for f in &reference.frames {
        let camera = camera_of(f);
        let frame = renderer.render(&camera);
        let embree = image::open(dir.join(&f.depth)).unwrap().into_luma16();
        assert_eq!(
            (embree.width(), embree.height()),
            (frame.width, frame.height)
        );
        let origin = camera.world_from_camera.translation.into();
        for (i, (&ours, e)) in frame.depth_m.iter().zip(embree.pixels()).enumerate() {
            let (u, v) = (i as u32 % frame.width, i as u32 / frame.width);
            let theirs = f32::from(e.0[0]) * reference.depth_unit_m;
            assert_eq!(
                ours > 0.0,
                theirs > 0.0,
                "frame {} pixel ({u}, {v}): ours {ours} m, Embree {theirs} m",
                f.frame
            );
            let tol = TOLERANCE_M + TOLERANCE_REL * theirs;
            assert!(
                (ours - theirs).abs() <= tol,
                "frame {} pixel ({u}, {v}): ours {ours} m, Embree {theirs} m",
                f.frame
            );
            // The exact field's ray cast (parry) along the same un-normalised pixel ray.
            let dir = camera.pixel_direction(u, v);
            let hit = exact.cast_ray(origin, dir, 100.0).map_or(0.0, |h| h.t);
            assert!(
                (ours - hit).abs() <= tol,
                "frame {} pixel ({u}, {v}): ours {ours} m, exact ray cast {hit} m",
                f.frame
            );
            compared += 1;
        }
    }
    assert_eq!(compared, 6 * 160 * 120);
}
