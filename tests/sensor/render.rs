//! The renderer against the exact ground truth (parry ray casts) on a shipped scene, and the
//! `usanet bias` / `usanet bench render` commands.

use std::path::Path;
use std::process::Command;
use std::sync::Arc;

use usanet::math::Vec3;
use usanet::scene::{GroundTruth, load_scene};
use usanet::sensor::{Camera, Intrinsics, NoiseConfig, NoiseModel, Renderer};

fn apartment() -> usanet::scene::Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets/apartment/apartment_1.scene_dataset_config.json");
    load_scene(&path, None).unwrap()
}

#[test]
fn depth_and_ids_match_parry_ground_truth_on_the_apartment() {
    let scene = Arc::new(apartment());
    let gt = GroundTruth::new(&scene).unwrap();
    let renderer = Renderer::new(scene.clone());
    let (lo, hi) = scene.bounds().unwrap();
    let floor = scene.floor_z().unwrap();
    let intr = Intrinsics::d435(96, 72);
    let mut compared = 0usize;
    let mut id_mismatch = 0usize;
    for k in 0..6 {
        let f = (k as f32 + 0.5) / 6.0;
        let x = lo.x + (hi.x - lo.x) * (0.25 + 0.5 * f);
        let y = lo.y + (hi.y - lo.y) * (0.75 - 0.5 * f);
        let cam = Camera::stretch_head(intr, x, y, floor, 1.1 * k as f32, -0.2);
        let frame = renderer.render(&cam);
        for v in 0..intr.height {
            for u in 0..intr.width {
                let i = frame.index(u, v);
                let dir = cam.pixel_direction(u, v);
                let truth = gt.cast_ray(cam.position(), dir, 1e4);
                match truth {
                    None => assert_eq!(frame.depth_m[i], 0.0, "pixel ({u},{v}) pose {k}"),
                    Some(h) => {
                        compared += 1;
                        assert!(
                            (frame.depth_m[i] - h.t).abs() <= 1e-4 * h.t.max(1.0),
                            "pose {k} pixel ({u},{v}): depth {} vs parry {}",
                            frame.depth_m[i],
                            h.t
                        );
                        // Ties at shared edges may pick the neighbouring object.
                        id_mismatch += usize::from(frame.instance_id[i] != h.instance_id);
                        assert!(frame.instance_id[i] != 0);
                    }
                }
            }
        }
    }
    assert!(compared > 30_000, "{compared}");
    assert!(
        (id_mismatch as f64) < 0.002 * compared as f64,
        "{id_mismatch} of {compared} ids differ"
    );
}

#[test]
fn noisy_frame_keeps_valid_pixels_near_the_truth() {
    let scene = Arc::new(apartment());
    let renderer = Renderer::new(scene.clone());
    let (lo, hi) = scene.bounds().unwrap();
    let cam = Camera::stretch_head(
        Intrinsics::d435(160, 120),
        0.5 * (lo.x + hi.x),
        0.5 * (lo.y + hi.y),
        scene.floor_z().unwrap(),
        0.3,
        0.0,
    );
    let clean = renderer.render(&cam);
    let mut noisy = clean.clone();
    let mut model = NoiseModel::new(NoiseConfig::realsense().with_seed(1)).unwrap();
    let reported = model.apply(&mut noisy, &cam.world_from_camera);
    let cfg = NoiseConfig::realsense().depth;
    for (z, n) in clean.depth_m.iter().zip(&noisy.depth_m) {
        if *n > 0.0 {
            assert!((0.3..=3.0).contains(z), "kept an out-of-range pixel {z}");
            assert!((n - z).abs() < 6.0 * cfg.sigma_m(*z) + 0.001, "{n} vs {z}");
        }
    }
    assert!(noisy.depth_m.iter().filter(|&&d| d > 0.0).count() > 1000);
    let moved = (Vec3::from(reported.translation) - cam.position()).length();
    assert!(moved > 0.0 && moved < 0.1, "{moved}");
}

#[test]
fn bias_command_writes_csv_and_png() {
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_usanet"))
        .args([
            "bias",
            "--sigma-c",
            "0.01",
            "--distance",
            "1.0",
            "--max-points",
            "1000",
            "--mc-trials",
            "50",
            "--out",
        ])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let bias = v["bias_at_max_points_m"].as_f64().unwrap();
    // The nearest of 1000 points at 1 m with sigma 1 cm lies ~3 cm short.
    assert!((0.025..0.036).contains(&bias), "{bias}");
    let csv = std::fs::read_to_string(dir.path().join("bias.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "n_points,expected_nearest_m,expected_bias_m,mc_nearest_m,mc_stderr_m"
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert!(rows.len() > 20);
    assert_eq!(rows[0][0], "1");
    assert_eq!(rows.last().unwrap()[0], "1000");
    let img = image::open(dir.path().join("bias.png")).unwrap();
    assert_eq!((img.width(), img.height()), (720, 480));
}

#[test]
fn bench_render_rejects_a_missing_pose_file() {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets/apartment/apartment_1.scene_dataset_config.json");
    let out = Command::new(env!("CARGO_BIN_EXE_usanet"))
        .args(["bench", "render"])
        .arg(&scene)
        .args(["--poses", "/nonexistent/scene.json", "--json"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("/nonexistent/scene.json"), "{err}");
}
