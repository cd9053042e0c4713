//! Importers of real scans: round trips of our own renders through Record3D, TUM RGB-D and
//! iSDF files, the pose-convention checks, the semantics paths, bad input, and training and
//! planning from an imported dataset without true poses or a noise model.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use usanet::import::{
    CameraConvention, ImportOptions, Semantics, WorldUp, export_isdf, export_r3d, export_tum,
    import_isdf, import_r3d, import_tum,
};
use usanet::math::{Affine3A, Mat4, Vec3};
use usanet::physics::{PhysicsScene, RobotConfig};
use usanet::scene::load_scene;
use usanet::sensor::{CaptureConfig, DatasetReader, Manifest, NoiseConfig, capture, write_dataset};

mod features;
mod training;

pub(crate) const KITCHEN: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/assets/kitchen/kitchen_2.scene_dataset_config.json"
);

/// A small noisy capture of the shipped kitchen written as a dataset under `dir`.
pub(crate) fn kitchen_dataset(dir: &Path, frames: usize, width: u32, height: u32) -> PathBuf {
    let scene = Arc::new(load_scene(Path::new(KITCHEN), None).unwrap());
    let physics = PhysicsScene::new(&scene, RobotConfig::default()).unwrap();
    let config = CaptureConfig {
        frames,
        width,
        height,
        look_up_every: 2,
        noise: NoiseConfig::realsense(),
        ..CaptureConfig::default()
    };
    let pb = usanet::progress::Silent;
    let captured = capture(scene.clone(), &physics, &config, &pb).unwrap();
    let manifest = Manifest::for_capture(KITCHEN.into(), None, &scene, &config, captured.len());
    let out = dir.join("capture");
    write_dataset(&out, &manifest, &captured, false, &pb).unwrap();
    out
}

fn shared_capture() -> &'static (tempfile::TempDir, PathBuf) {
    static CAPTURE: std::sync::OnceLock<(tempfile::TempDir, PathBuf)> = std::sync::OnceLock::new();
    CAPTURE.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let ds = kitchen_dataset(dir.path(), 24, 64, 48);
        (dir, ds)
    })
}

fn max_pose_diff(a: &Affine3A, b: &Affine3A) -> f32 {
    (Mat4::from(*a) - Mat4::from(*b))
        .to_cols_array()
        .iter()
        .fold(0.0f32, |m, v| m.max(v.abs()))
}

/// Every frame of `back` matches `orig`: same size and intrinsics, depth within `depth_tol`
/// (and valid exactly where the original is), reported poses within 1e-5, colour within
/// `rgb_tol` on average; no true pose and no noise model.
fn assert_same_frames(orig: &DatasetReader, back: &DatasetReader, depth_tol: f32, rgb_tol: f32) {
    assert_eq!(back.len(), orig.len());
    assert!(back.manifest.noise.is_none());
    let (a, b) = (orig.manifest.intrinsics, back.manifest.intrinsics);
    assert_eq!((a.width, a.height), (b.width, b.height));
    for (x, y) in [(a.fx, b.fx), (a.fy, b.fy), (a.cx, b.cx), (a.cy, b.cy)] {
        assert!((x - y).abs() < 1e-4, "intrinsics {a:?} vs {b:?}");
    }
    for i in 0..orig.len() {
        let (o, r) = (orig.frame(i).unwrap(), back.frame(i).unwrap());
        assert!(r.world_from_camera_true.is_none());
        let d = max_pose_diff(&o.world_from_camera, &r.world_from_camera);
        assert!(d <= 1e-5, "frame {i}: pose differs by {d}");
        for (k, (x, y)) in o.frame.depth_m.iter().zip(&r.frame.depth_m).enumerate() {
            assert_eq!(
                *x > 0.0,
                *y > 0.0,
                "frame {i} pixel {k}: validity {x} vs {y}"
            );
            assert!(
                (x - y).abs() <= depth_tol,
                "frame {i} pixel {k}: depth {x} vs {y}"
            );
        }
        let rgb_err = o
            .frame
            .rgb
            .iter()
            .zip(&r.frame.rgb)
            .flat_map(|(p, q)| (0..3).map(move |c| f32::from(p[c].abs_diff(q[c]))))
            .sum::<f32>()
            / (3 * o.frame.rgb.len()) as f32;
        assert!(
            rgb_err <= rgb_tol,
            "frame {i}: colour differs by {rgb_err} on average"
        );
    }
}

fn z_up() -> ImportOptions {
    ImportOptions {
        world_up: Some(WorldUp::Z),
        ..ImportOptions::default()
    }
}

#[test]
fn record3d_round_trip_matches_the_capture_and_checks_its_convention() {
    let (_keep, ds) = shared_capture();
    let orig = DatasetReader::open(ds).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let r3d = dir.path().join("scan.r3d");
    export_r3d(&orig, &r3d).unwrap();
    let out = dir.path().join("imported");
    // The format's own conventions (ARKit: Y-up world, OpenGL camera), nothing overridden.
    let s = import_r3d(&r3d, &out, &ImportOptions::default()).unwrap();
    assert_eq!(s.frames, orig.len());
    let back = DatasetReader::open(&out).unwrap();
    // float32 depth re-quantised to the dataset's millimetres: exact; JPEG colour: close.
    assert_same_frames(&orig, &back, 1e-6, 6.0);
    let import = back.manifest.import.clone().unwrap();
    assert_eq!(import.format, "r3d");
    assert!(import.pose_convention.contains("ARKit"), "{import:?}");
    assert!(
        s.check.pairs >= 3 && s.check.agreement > 0.6,
        "{:?}",
        s.check
    );
    assert!(s.check.fits());
    // The same file read with the wrong camera convention: the check says so.
    let wrong = ImportOptions {
        camera: Some(CameraConvention::OpenCv),
        ..ImportOptions::default()
    };
    let s = import_r3d(&r3d, &dir.path().join("wrong"), &wrong).unwrap();
    assert!(!s.check.fits() && s.check.agreement < 0.5, "{:?}", s.check);
}

#[test]
fn tum_round_trip_matches_the_capture() {
    let (_keep, ds) = shared_capture();
    let orig = DatasetReader::open(ds).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let tum = dir.path().join("rgbd_dataset_ours");
    export_tum(&orig, &tum).unwrap();
    let out = dir.path().join("imported");
    let s = import_tum(&tum, &out, &z_up()).unwrap();
    assert_eq!(s.frames, orig.len());
    // 5000 units per metre hold our millimetres exactly; PNG colour is lossless.
    assert_same_frames(&orig, &DatasetReader::open(&out).unwrap(), 1e-6, 0.0);
    assert!(s.check.agreement > 0.6, "{:?}", s.check);
    // The default world up (estimated from the cameras) finds our Z-up world within 2 degrees.
    let s = import_tum(&tum, &dir.path().join("auto"), &ImportOptions::default()).unwrap();
    assert!(
        s.input_up.angle_between(Vec3::Z) < 2f32.to_radians(),
        "{}",
        s.input_up
    );
    // A wrong camera convention is caught.
    let wrong = ImportOptions {
        camera: Some(CameraConvention::OpenGl),
        ..z_up()
    };
    let s = import_tum(&tum, &dir.path().join("wrong"), &wrong).unwrap();
    assert!(!s.check.fits(), "{:?}", s.check);
}

#[test]
fn tum_associates_by_timestamp_and_interpolates_poses() {
    let (_keep, ds) = shared_capture();
    let orig = DatasetReader::open(ds).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let tum = dir.path().join("seq");
    export_tum(&orig, &tum).unwrap();
    // Colour images 10 ms late (within TUM's 20 ms), the ground truth resampled halfway between
    // frames plus the first and last: frames 1..n-1 interpolate between neighbours.
    let shift = |file: &str, dt: f64| {
        let p = tum.join(file);
        let text = std::fs::read_to_string(&p).unwrap();
        let out: Vec<String> = text
            .lines()
            .map(|l| {
                if l.starts_with('#') {
                    return l.to_string();
                }
                let (t, rest) = l.split_once(' ').unwrap();
                format!("{:.6} {rest}", t.parse::<f64>().unwrap() + dt)
            })
            .collect();
        std::fs::write(&p, out.join("\n")).unwrap();
    };
    shift("rgb.txt", 0.01);
    let gt = std::fs::read_to_string(tum.join("groundtruth.txt")).unwrap();
    let lines: Vec<&str> = gt.lines().filter(|l| !l.starts_with('#')).collect();
    let parse = |l: &str| -> Vec<f64> { l.split(' ').map(|v| v.parse().unwrap()).collect() };
    let mut out = vec![lines[0].to_string()];
    for w in lines.windows(2) {
        let (a, b) = (parse(w[0]), parse(w[1]));
        // Positions halfway; rotations kept from `a` (a slerp at 0.5 of equal rotations is
        // exact only when they are equal, so compare positions below).
        let mid: Vec<String> = (0..8)
            .map(|k| {
                if k == 0 || k > 3 {
                    format!("{}", if k == 0 { 0.5 * (a[0] + b[0]) } else { a[k] })
                } else {
                    format!("{}", 0.5 * (a[k] + b[k]))
                }
            })
            .collect();
        out.push(mid.join(" "));
    }
    out.push(lines[lines.len() - 1].to_string());
    std::fs::write(tum.join("groundtruth.txt"), out.join("\n")).unwrap();
    let imported = dir.path().join("imported");
    let s = import_tum(&tum, &imported, &z_up()).unwrap();
    assert_eq!(s.frames, orig.len());
    let back = DatasetReader::open(&imported).unwrap();
    for i in 1..orig.len() - 1 {
        let (o, r) = (orig.frame(i).unwrap(), back.frame(i).unwrap());
        let (p, q) = (
            Vec3::from(orig.frame(i - 1).unwrap().world_from_camera.translation),
            Vec3::from(orig.frame(i + 1).unwrap().world_from_camera.translation),
        );
        let want = 0.5 * (0.5 * (p + Vec3::from(o.world_from_camera.translation)))
            + 0.5 * (0.5 * (Vec3::from(o.world_from_camera.translation) + q));
        let got = Vec3::from(r.world_from_camera.translation);
        assert!((got - want).length() < 1e-4, "frame {i}: {got} vs {want}");
    }
}

#[test]
fn isdf_round_trip_matches_the_capture() {
    let (_keep, ds) = shared_capture();
    let orig = DatasetReader::open(ds).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    export_isdf(&orig, &seq).unwrap();
    let out = dir.path().join("imported");
    let s = import_isdf(&seq, None, &out, &z_up()).unwrap();
    assert_eq!(s.frames, orig.len());
    assert_same_frames(&orig, &DatasetReader::open(&out).unwrap(), 1e-6, 0.0);
    assert!(s.check.agreement > 0.6, "{:?}", s.check);
    // Transposed poses (a column-major traj.txt read as row-major) are caught: the file is
    // refused (the last row is not 0 0 0 1) rather than imported wrong.
    let traj = std::fs::read_to_string(seq.join("traj.txt")).unwrap();
    let transposed: Vec<String> = traj
        .lines()
        .map(|l| {
            let v: Vec<&str> = l.split(' ').collect();
            (0..16)
                .map(|k| v[(k % 4) * 4 + k / 4])
                .collect::<Vec<_>>()
                .join(" ")
        })
        .collect();
    std::fs::write(seq.join("traj.txt"), transposed.join("\n")).unwrap();
    let e = import_isdf(&seq, None, &dir.path().join("t"), &z_up()).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("traj.txt") && msg.contains("line 1"), "{msg}");
}

#[test]
fn masks_and_labels_become_the_semantic_images_and_objects() {
    let (_keep, ds) = shared_capture();
    let orig = DatasetReader::open(ds).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    export_isdf(&orig, &seq).unwrap();
    // A "segmenter" output: the true instance ids, named after the input frames; labels for
    // all objects but one, whose pixels must become "no object".
    let masks = dir.path().join("masks");
    std::fs::create_dir(&masks).unwrap();
    let dropped = orig.manifest.objects[0].instance_id;
    for i in 0..orig.len() {
        let f = orig.frame(i).unwrap();
        let ids: Vec<u16> = f.frame.instance_id.iter().map(|&v| v as u16).collect();
        image::ImageBuffer::<image::Luma<u16>, _>::from_raw(f.frame.width, f.frame.height, ids)
            .unwrap()
            .save(masks.join(format!("frame{i:06}.png")))
            .unwrap();
    }
    let table: serde_json::Map<String, serde_json::Value> = orig
        .manifest
        .objects
        .iter()
        .filter(|o| o.instance_id != dropped)
        .map(|o| {
            (
                o.instance_id.to_string(),
                serde_json::json!({"label": o.label}),
            )
        })
        .collect();
    let labels = dir.path().join("labels.json");
    std::fs::write(&labels, serde_json::Value::Object(table).to_string()).unwrap();
    let options = ImportOptions {
        semantics: Semantics::Masks {
            dir: masks.clone(),
            labels: labels.clone(),
            features: None,
        },
        ..z_up()
    };
    let out = dir.path().join("imported");
    let s = import_isdf(&seq, None, &out, &options).unwrap();
    assert_eq!(s.objects, orig.manifest.objects.len() - 1);
    let back = DatasetReader::open(&out).unwrap();
    assert_eq!(back.manifest.import.as_ref().unwrap().semantics, "masks");
    assert_eq!(back.manifest.objects.len(), orig.manifest.objects.len() - 1);
    let mut seen = 0;
    for i in 0..orig.len() {
        let (o, r) = (orig.frame(i).unwrap(), back.frame(i).unwrap());
        for (a, b) in o.frame.instance_id.iter().zip(&r.frame.instance_id) {
            let want = if *a == dropped { 0 } else { *a };
            assert_eq!(*b, want);
            seen += usize::from(*b > 0);
        }
    }
    assert!(seen > 1000, "{seen} labelled pixels");
    // Geometry only (the default): no objects, every pixel "no object".
    let out = dir.path().join("geometry");
    let s = import_isdf(&seq, None, &out, &z_up()).unwrap();
    assert_eq!(s.objects, 0);
    let back = DatasetReader::open(&out).unwrap();
    assert!(back.manifest.objects.is_empty());
    assert!(
        back.frame(0)
            .unwrap()
            .frame
            .instance_id
            .iter()
            .all(|&i| i == 0)
    );
    // A missing mask and a malformed table are errors naming the file.
    std::fs::remove_file(masks.join("frame000003.png")).unwrap();
    let e = import_isdf(&seq, None, &dir.path().join("x"), &options).unwrap_err();
    assert!(e.to_string().contains("mask of frame 3"), "{e}");
    std::fs::write(&labels, r#"{"one": "sofa"}"#).unwrap();
    let e = import_isdf(&seq, None, &dir.path().join("y"), &options).unwrap_err();
    assert!(
        e.to_string().contains("labels.json") && e.to_string().contains("\"one\""),
        "{e}"
    );
}

#[test]
fn bad_and_truncated_inputs_are_typed_errors_naming_file_and_field() {
    let (_keep, ds) = shared_capture();
    let orig = DatasetReader::open(ds).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let r3d = dir.path().join("scan.r3d");
    export_r3d(&orig, &r3d).unwrap();
    let bytes = std::fs::read(&r3d).unwrap();
    let o = ImportOptions::default();
    let out = dir.path().join("out");
    // Truncated anywhere: an error (never a panic), naming the file.
    for cut in [0, 10, bytes.len() / 3, bytes.len() / 2, bytes.len() - 30] {
        let t = dir.path().join(format!("cut{cut}.r3d"));
        std::fs::write(&t, &bytes[..cut]).unwrap();
        let e = import_r3d(&t, &out, &o).unwrap_err().to_string();
        assert!(e.contains(&format!("cut{cut}.r3d")), "{e}");
        assert!(!out.exists());
    }
    // A depth entry that is not LZFSE, and metadata with a bad field.
    let rewrite = |name: &str, f: &dyn Fn(&str, Vec<u8>) -> Vec<u8>| {
        let mut zin = zip::ZipArchive::new(std::fs::File::open(&r3d).unwrap()).unwrap();
        let p = dir.path().join(name);
        let mut zout = zip::ZipWriter::new(std::fs::File::create(&p).unwrap());
        for k in 0..zin.len() {
            let mut e = zin.by_index(k).unwrap();
            let entry = e.name().unwrap().to_string();
            let mut data = Vec::new();
            std::io::Read::read_to_end(&mut e, &mut data).unwrap();
            zout.start_file(entry.clone(), zip::write::SimpleFileOptions::default())
                .unwrap();
            std::io::Write::write_all(&mut zout, &f(&entry, data)).unwrap();
        }
        zout.finish().unwrap();
        p
    };
    let p = rewrite("baddepth.r3d", &|n, d| {
        if n == "rgbd/2.depth" {
            d[..d.len() / 2].to_vec()
        } else {
            d
        }
    });
    let e = import_r3d(&p, &out, &o).unwrap_err().to_string();
    assert!(e.contains("rgbd/2.depth") && e.contains("depth"), "{e}");
    let p = rewrite("badk.r3d", &|n, d| {
        if n == "metadata" {
            let mut v: serde_json::Value = serde_json::from_slice(&d).unwrap();
            v["K"] = serde_json::json!([1, 2, 3]);
            v.to_string().into_bytes()
        } else {
            d
        }
    });
    let e = import_r3d(&p, &out, &o).unwrap_err().to_string();
    assert!(e.contains("metadata.K"), "{e}");
    let p = rewrite("badpose.r3d", &|n, d| {
        if n == "metadata" {
            let mut v: serde_json::Value = serde_json::from_slice(&d).unwrap();
            v["poses"][1] = serde_json::json!([0, 0, 0]);
            v.to_string().into_bytes()
        } else {
            d
        }
    });
    let e = import_r3d(&p, &out, &o).unwrap_err().to_string();
    assert!(e.contains("metadata.poses[1]"), "{e}");
    // TUM: a malformed ground-truth line and a missing depth image.
    let tum = dir.path().join("tum");
    export_tum(&orig, &tum).unwrap();
    let gt = tum.join("groundtruth.txt");
    let text = std::fs::read_to_string(&gt).unwrap();
    let broken: Vec<String> = text
        .lines()
        .enumerate()
        .map(|(n, l)| {
            if n == 3 {
                "1000.066667 1 2 x 0 0 0 1".into()
            } else {
                l.to_string()
            }
        })
        .collect();
    std::fs::write(&gt, broken.join("\n")).unwrap();
    let e = import_tum(&tum, &out, &o).unwrap_err().to_string();
    assert!(e.contains("groundtruth.txt") && e.contains("line 4"), "{e}");
    std::fs::write(&gt, text).unwrap();
    let depth = std::fs::read_to_string(tum.join("depth.txt")).unwrap();
    let first = depth.lines().find(|l| !l.starts_with('#')).unwrap();
    std::fs::remove_file(tum.join(first.split(' ').nth(1).unwrap())).unwrap();
    let e = import_tum(&tum, &out, &o).unwrap_err().to_string();
    assert!(e.contains("depth/1000.000000.png"), "{e}");
    assert!(!out.exists());
    // iSDF: no camera JSON, and frames that do not match the poses.
    let seq = dir.path().join("isdf");
    export_isdf(&orig, &seq).unwrap();
    std::fs::remove_file(seq.join("results/depth000005.png")).unwrap();
    let e = import_isdf(&seq, None, &out, &o).unwrap_err().to_string();
    assert!(e.contains("traj.txt") && e.contains("depth* images"), "{e}");
    std::fs::remove_file(seq.join("camera.json")).unwrap();
    let e = import_isdf(&seq, None, &out, &o).unwrap_err().to_string();
    assert!(e.contains("camera"), "{e}");
}
