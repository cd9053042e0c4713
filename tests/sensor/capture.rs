//! Capture, datasets on disk, point-cloud fusion, the occupancy baseline against ground-truth
//! free space, and the SDF bias in captured data.

use std::collections::HashMap;
use std::sync::Arc;

use rand::{Rng, SeedableRng};
use usanet::math::Vec3;
use usanet::physics::{PhysicsScene, RobotConfig};
use usanet::scene::{GroundTruth, Scene};
use usanet::sensor::{
    CaptureConfig, CapturedFrame, DATASET_VERSION, DatasetError, DatasetReader, Intrinsics,
    Manifest, NoiseConfig, ObjectEntry, OccupancyConfig, OccupancyMapBuilder, SdfBias, capture,
    free_space_grid, fuse_point_cloud, write_dataset,
};

use super::trajectory::two_rooms;

fn captured(
    frames: usize,
    noise: NoiseConfig,
) -> (Arc<Scene>, PhysicsScene, Vec<CapturedFrame>, CaptureConfig) {
    let scene = Arc::new(two_rooms());
    let physics = PhysicsScene::new(&scene, RobotConfig::default()).unwrap();
    let config = CaptureConfig {
        frames,
        noise,
        look_up_every: 0,
        ..CaptureConfig::default()
    };
    let pb = usanet::progress::Silent;
    let frames = capture(scene.clone(), &physics, &config, &pb).unwrap();
    (scene, physics, frames, config)
}

fn manifest(scene: &Scene, config: &CaptureConfig, frames: usize) -> Manifest {
    Manifest {
        version: DATASET_VERSION,
        scene: "two_rooms".into(),
        scene_name: None,
        noise: Some(config.noise),
        intrinsics: Intrinsics::d435(config.width, config.height),
        frames,
        depth_scale_m: 0.001,
        objects: scene
            .objects
            .iter()
            .map(|o| ObjectEntry {
                instance_id: o.instance_id,
                label: o.label.clone(),
                description: o.description.clone(),
                feature: None,
            })
            .collect(),
        seed: 0,
        import: None,
    }
}

#[test]
fn dataset_round_trip_and_atomic_replacement() {
    let (scene, _, frames, config) = captured(8, NoiseConfig::realsense());
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ds");
    let m = manifest(&scene, &config, frames.len());
    let pb = usanet::progress::Silent;
    write_dataset(&out, &m, &frames, false, &pb).unwrap();
    let reader = DatasetReader::open(&out).unwrap();
    assert_eq!(reader.manifest, m);
    assert_eq!(reader.len(), 8);
    for (i, f) in frames.iter().enumerate() {
        let back = reader.frame(i).unwrap();
        assert_eq!(back.frame.instance_id, f.frame.instance_id);
        assert_eq!(back.frame.rgb, f.frame.rgb);
        for (a, b) in back.frame.depth_m.iter().zip(&f.frame.depth_m) {
            assert!(
                (a - b).abs() <= 0.0005 + 1e-6,
                "1 mm quantisation: {a} vs {b}"
            );
        }
        assert_eq!(back.world_from_camera, f.world_from_camera);
        assert_eq!(back.world_from_camera_true, f.world_from_camera_true);
        assert_ne!(
            Some(f.world_from_camera),
            f.world_from_camera_true,
            "realsense reports a noisy pose"
        );
    }
    // No temporary folders left beside the dataset.
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, vec!["ds".to_string()]);
    // Existing dataset: refused without force, untouched.
    let err = write_dataset(&out, &m, &frames[..2], false, &pb).unwrap_err();
    assert!(matches!(err, DatasetError::Exists(_)));
    assert_eq!(DatasetReader::open(&out).unwrap().len(), 8);
    // With force it is replaced.
    let m2 = manifest(&scene, &config, 2);
    write_dataset(&out, &m2, &frames[..2], true, &pb).unwrap();
    assert_eq!(DatasetReader::open(&out).unwrap().len(), 2);
}

#[test]
fn reader_rejects_damaged_datasets_naming_the_file() {
    let (scene, _, frames, config) = captured(3, NoiseConfig::none());
    let dir = tempfile::tempdir().unwrap();
    let pb = usanet::progress::Silent;
    let fresh = |name: &str| {
        let p = dir.path().join(name);
        write_dataset(&p, &manifest(&scene, &config, 3), &frames, false, &pb).unwrap();
        p
    };
    let a = fresh("a");
    std::fs::remove_file(a.join("depth/000001.png")).unwrap();
    let e = DatasetReader::open(&a).unwrap_err().to_string();
    assert!(e.contains("depth/000001.png"), "{e}");
    let b = fresh("b");
    let text = std::fs::read_to_string(b.join("manifest.json"))
        .unwrap()
        .replace("\"version\": 1", "\"version\": 99");
    std::fs::write(b.join("manifest.json"), text).unwrap();
    let e = DatasetReader::open(&b).unwrap_err().to_string();
    assert!(e.contains("manifest.json") && e.contains("99"), "{e}");
    let c = fresh("c");
    std::fs::write(c.join("frames.jsonl"), "{\"index\": 0}\n").unwrap();
    let e = DatasetReader::open(&c).unwrap_err().to_string();
    assert!(e.contains("frames.jsonl") && e.contains("line 1"), "{e}");
    let d = fresh("d");
    std::fs::write(d.join("semantic/000002.png"), b"not a png").unwrap();
    let reader = DatasetReader::open(&d).unwrap();
    let e = reader.frame(2).unwrap_err().to_string();
    assert!(e.contains("semantic/000002.png"), "{e}");
    assert!(reader.frame(7).is_err());
}

#[test]
fn capture_is_deterministic() {
    let (_, _, a, _) = captured(6, NoiseConfig::realsense());
    let (_, _, b, _) = captured(6, NoiseConfig::realsense());
    assert_eq!(a, b);
}

#[test]
fn exact_point_cloud_lies_on_the_surfaces_and_ids_match() {
    let (scene, _, frames, config) = captured(12, NoiseConfig::none());
    let intr = Intrinsics::d435(config.width, config.height);
    let cloud = fuse_point_cloud(&frames, &intr, true);
    assert!(cloud.len() > 12 * 160 * 120 / 2);
    let gt = GroundTruth::new(&scene).unwrap();
    let (mut checked, mut same_id) = (0, 0);
    for p in cloud.iter().step_by(97) {
        let d = gt.distance(p.position);
        assert!(
            d.distance_m() < 1e-3,
            "point {:?} is {} m off the surface",
            p.position,
            d.distance_m()
        );
        checked += 1;
        same_id += usize::from(d.instance_id == p.instance_id);
    }
    // The pixel's id is the object the point lies on (ties only where two surfaces touch).
    assert!(
        same_id * 100 >= checked * 95,
        "{same_id} of {checked} ids agree with the ground truth"
    );
}

#[test]
fn occupancy_baseline_matches_ground_truth_free_space() {
    let (_, physics, frames, config) = captured(150, NoiseConfig::none());
    let intr = Intrinsics::d435(config.width, config.height);
    let (lo, hi) = physics.bounds();
    let mut map = OccupancyMapBuilder::new(
        lo.truncate(),
        hi.truncate(),
        physics.floor_z(),
        OccupancyConfig::default(),
    );
    for f in &frames {
        let pts: Vec<Vec3> = usanet::sensor::frame_points(f, &intr, true)
            .iter()
            .map(|p| p.position)
            .collect();
        map.add_frame(&pts);
    }
    let built = map.build();
    // Ground truth: where the robot (radius 0.28 m) fits, from rapier, on the same cells.
    let truth = free_space_grid(&physics, OccupancyConfig::default().cell_m, 0.0).unwrap();
    assert_eq!((built.width, built.height), (truth.width, truth.height));
    let (mut inter, mut union) = (0, 0);
    for (a, b) in built.data.iter().zip(&truth.data) {
        let (fa, fb) = (!a, !b);
        inter += usize::from(fa && fb);
        union += usize::from(fa || fb);
    }
    let iou = inter as f32 / union.max(1) as f32;
    assert!(
        iou > 0.9,
        "navigable IoU of the baseline vs ground truth: {iou}"
    );
    // Never free where the robot would collide (a few cells of slack at the inflation boundary).
    let false_free = built
        .data
        .iter()
        .zip(&truth.data)
        .filter(|(a, b)| !**a && **b)
        .count();
    eprintln!("baseline vs truth: IoU {iou:.3}, {false_free} falsely free cells of {inter} free");
    assert!(
        false_free * 20 < inter,
        "{false_free} cells free in the map but blocked in truth"
    );
}

/// Nearest-point distances through a voxel hash (cells of `cell` metres).
fn nearest(cloud: &[Vec3], queries: &[Vec3], cell: f32) -> Vec<f32> {
    let key = |p: Vec3| {
        (
            (p.x / cell).floor() as i32,
            (p.y / cell).floor() as i32,
            (p.z / cell).floor() as i32,
        )
    };
    let mut hash: HashMap<(i32, i32, i32), Vec<Vec3>> = HashMap::new();
    for p in cloud {
        hash.entry(key(*p)).or_default().push(*p);
    }
    queries
        .iter()
        .map(|q| {
            let (x, y, z) = key(*q);
            let mut best = f32::INFINITY;
            for dx in -2..=2 {
                for dy in -2..=2 {
                    for dz in -2..=2 {
                        if let Some(ps) = hash.get(&(x + dx, y + dy, z + dz)) {
                            for p in ps {
                                best = best.min((*p - *q).length());
                            }
                        }
                    }
                }
            }
            best
        })
        .collect()
}

#[test]
fn noisy_clouds_underestimate_the_sdf_as_the_bias_model_predicts() {
    let d_true = 0.15f32;
    let mut bias = Vec::new();
    for noise in [NoiseConfig::none(), NoiseConfig::realsense()] {
        let (scene, _, frames, config) = captured(60, noise);
        let intr = Intrinsics::d435(config.width, config.height);
        let cloud: Vec<Vec3> = fuse_point_cloud(&frames, &intr, false)
            .iter()
            .map(|p| p.position)
            .collect();
        let gt = GroundTruth::new(&scene).unwrap();
        // Query points at a known true distance from the surfaces, where the cloud is dense.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut queries = Vec::new();
        while queries.len() < 400 {
            let p = cloud[rng.random_range(0..cloud.len())];
            let d = gt.distance(p);
            let n = (p - d.closest_point).normalize_or_zero();
            let q = d.closest_point + n * d_true;
            let dq = gt.distance(q);
            if n != Vec3::ZERO && (dq.distance_m() - d_true).abs() < 1e-3 && q.z > 0.3 && q.z < 2.2
            {
                queries.push(q);
            }
        }
        let nn = nearest(&cloud, &queries, 0.1);
        let mean = nn.iter().map(|&x| d_true - x).sum::<f32>() / nn.len() as f32;
        // Surface density of the cloud around the queries' foot points (points per m^2 within 5 cm).
        let r = 0.05f32;
        let feet: Vec<Vec3> = queries
            .iter()
            .map(|q| gt.distance(*q).closest_point)
            .collect();
        let counts: Vec<usize> = feet
            .iter()
            .map(|f| {
                cloud
                    .iter()
                    .filter(|p| (**p - *f).length_squared() < r * r)
                    .count()
            })
            .collect();
        let density = counts.iter().sum::<usize>() as f64
            / counts.len() as f64
            / (std::f64::consts::PI * f64::from(r * r));
        bias.push((mean, density));
    }
    let ((clean, _), (noisy, density)) = (bias[0], bias[1]);
    let model = SdfBias::from_noise(&NoiseConfig::realsense(), 2.0, density).unwrap();
    let predicted = model.correction_m(f64::from(d_true)).unwrap() as f32;
    eprintln!(
        "measured underestimate: clean {clean:.4} m, noisy {noisy:.4} m; model {predicted:.4} m"
    );
    assert!(clean.abs() < 0.01, "exact data has no bias: {clean}");
    assert!(
        noisy - clean > 0.003,
        "noise makes the SDF underestimate: {noisy} vs {clean}"
    );
    // The paper's model, at the cloud's measured density, predicts the size of the effect.
    let excess = noisy - clean;
    eprintln!("density {density:.0} points/m^2, excess {excess:.4} m");
    assert!(
        (excess - predicted).abs() < 0.5 * predicted,
        "measured {excess} vs model {predicted}"
    );
}

#[test]
fn dataset_becomes_training_data_on_the_true_surfaces() {
    let (scene, _, frames, config) = captured(6, NoiseConfig::none());
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ds");
    let pb = usanet::progress::Silent;
    write_dataset(
        &out,
        &manifest(&scene, &config, frames.len()),
        &frames,
        false,
        &pb,
    )
    .unwrap();
    let data = usanet::map::InMemoryData::from_dataset(&out).unwrap();
    assert_eq!(data.frames.len(), 6);
    assert_eq!(data.noise, Some(NoiseConfig::none()));
    let ids: Vec<u32> = data.objects.iter().map(|o| o.instance_id).collect();
    let truth_ids: Vec<u32> = scene.objects.iter().map(|o| o.instance_id).collect();
    assert_eq!(ids, truth_ids);
    // Every back-projected point lies on the surface of the object its pixel saw (depth is
    // stored in millimetres, so a few millimetres of quantisation).
    let truth = GroundTruth::new(&scene).unwrap();
    let mut n = 0;
    for f in &data.frames {
        assert!(!f.points.is_empty());
        for (p, id) in f.points.iter().zip(&f.instance_ids).step_by(7) {
            let d = truth.distance(*p);
            assert!(d.signed_distance_m.abs() < 4e-3, "{p:?}: {d:?}");
            if *id != 0 && d.instance_id != 0 {
                n += usize::from(d.instance_id == *id);
            }
        }
    }
    assert!(n > 100, "{n} points matched their object");
    // A folder that is not a dataset names the file it lacks.
    let err = usanet::map::InMemoryData::from_dataset(dir.path()).unwrap_err();
    assert!(err.to_string().contains("manifest.json"), "{err}");
}

#[test]
fn look_up_frames_see_the_ceiling_that_the_downward_view_misses() {
    // The two rooms with a ceiling.
    let mut boxes = super::trajectory::two_rooms_boxes();
    boxes.push((
        "ceiling",
        Vec3::new(-0.1, -0.1, 2.5),
        Vec3::new(8.1, 4.1, 2.6),
    ));
    let scene = Arc::new(crate::common::scene_of_boxes(&boxes));
    let ceiling = scene
        .objects
        .iter()
        .find(|o| o.label == "ceiling")
        .unwrap()
        .instance_id;
    let physics = PhysicsScene::new(&scene, RobotConfig::default()).unwrap();
    let config = CaptureConfig {
        frames: 7,
        width: 64,
        height: 48,
        noise: NoiseConfig::none(),
        ..CaptureConfig::default()
    };
    assert_eq!((config.look_up_every, config.total_frames()), (3, 10));
    let pb = usanet::progress::Silent;
    let frames = capture(scene.clone(), &physics, &config, &pb).unwrap();
    assert_eq!(frames.len(), 10);
    let ceiling_share = |f: &CapturedFrame| {
        f.frame
            .instance_id
            .iter()
            .filter(|&&i| i == ceiling)
            .count() as f32
            / f.frame.instance_id.len() as f32
    };
    // Poses 0, 3 and 6 are followed by their look-up frame: same position, tilted up.
    // (A look-up frame facing a near wall may see none; on average they see plenty.)
    let up = [1usize, 5, 9];
    let mut up_share = 0.0;
    for (i, f) in frames.iter().enumerate() {
        let share = ceiling_share(f);
        let forward_z = f.world_from_camera_true.unwrap().matrix3.x_axis.z;
        if up.contains(&i) {
            assert_eq!(
                f.world_from_camera_true.unwrap().translation,
                frames[i - 1].world_from_camera_true.unwrap().translation
            );
            assert!((forward_z - 30f32.to_radians().sin()).abs() < 1e-4);
            up_share += share / up.len() as f32;
        } else {
            assert!((forward_z + 20f32.to_radians().sin()).abs() < 1e-4);
            assert!(share < 0.01, "downward frame {i}: ceiling share {share}");
        }
    }
    assert!(
        up_share > 0.15,
        "look-up frames: mean ceiling share {up_share}"
    );
    let never = CaptureConfig {
        look_up_every: 0,
        ..config.clone()
    };
    assert_eq!(
        capture(scene.clone(), &physics, &never, &pb).unwrap().len(),
        7
    );
    let bad = CaptureConfig {
        look_up_pitch_deg: f32::NAN,
        ..config
    };
    let err = capture(scene, &physics, &bad, &pb).unwrap_err();
    assert!(err.to_string().contains("look_up_pitch_deg"), "{err}");
}
