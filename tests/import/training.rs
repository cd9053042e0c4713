//! Training and planning from imported scans: no true poses, no noise model; a map trained
//! from an import plans the same paths as one trained from the original capture.

use std::path::Path;
use std::process::Command;

use usanet::embed::{Embedder, HashedConfig};
use usanet::import::{ImportOptions, Semantics, WorldUp, export_tum, import_tum};
use usanet::map::{
    BiasCorrection, FrameEvalConfig, InMemoryData, MapConfig, TrainedMap, Trainer,
    evaluate_on_frames,
};
use usanet::math::{Vec2, Vec3};
use usanet::plan::{Goal, GridPlanner, GridPlannerConfig, Planner};
use usanet::sensor::DatasetReader;

fn hashed() -> Box<dyn Embedder> {
    Box::new(HashedConfig::default().init().unwrap())
}

fn tiny_config() -> MapConfig {
    MapConfig {
        hidden_width: 32,
        layers: 2,
        samples_per_batch: 512,
        contrastive_samples: 64,
        frames_per_batch: 4,
        points_per_frame: 256,
        checkpoint_every: 0,
        bias_correction: BiasCorrection::Off,
        ..MapConfig::default()
    }
}

fn train(data: &InMemoryData, dir: &Path, steps: u64) -> TrainedMap {
    let mut t = Trainer::new(tiny_config(), data, hashed().as_ref()).unwrap();
    t.train(data, steps, &usanet::progress::Silent, Some(dir))
        .unwrap();
    TrainedMap::load(dir, hashed()).unwrap()
}

fn planner(map: &TrainedMap) -> GridPlanner<'_, TrainedMap> {
    let o = map.observed().expect("the map keeps its observed space");
    let (lo, hi) = o.bounds();
    let config = GridPlannerConfig {
        snap_m: 1.0,
        robot_radius_m: 0.15,
        buffer_m: 0.0,
        ..GridPlannerConfig::default()
    };
    GridPlanner::new(map, lo, hi, o.floor_z, config).unwrap()
}

#[test]
fn a_map_trained_from_an_import_plans_like_one_from_the_capture() {
    let dir = tempfile::tempdir().unwrap();
    let ds = super::kitchen_dataset(dir.path(), 16, 64, 48);
    let orig = DatasetReader::open(&ds).unwrap();
    // The import carries the same semantics: masks from the capture's instance ids and its
    // object table as the label table.
    let tum = dir.path().join("tum");
    export_tum(&orig, &tum).unwrap();
    let masks = dir.path().join("masks");
    std::fs::create_dir(&masks).unwrap();
    for i in 0..orig.len() {
        let f = orig.frame(i).unwrap();
        let ids: Vec<u16> = f.frame.instance_id.iter().map(|&v| v as u16).collect();
        image::ImageBuffer::<image::Luma<u16>, _>::from_raw(f.frame.width, f.frame.height, ids)
            .unwrap()
            .save(masks.join(format!("{i:06}.png")))
            .unwrap();
    }
    let labels = dir.path().join("labels.json");
    let table: Vec<serde_json::Value> = orig
        .manifest
        .objects
        .iter()
        .map(|o| {
            serde_json::json!({"instance_id": o.instance_id, "label": o.label,
                               "description": o.description})
        })
        .collect();
    std::fs::write(&labels, serde_json::Value::Array(table).to_string()).unwrap();
    let imported = dir.path().join("imported");
    let options = ImportOptions {
        semantics: Semantics::Masks {
            dir: masks,
            labels,
            features: None,
        },
        world_up: Some(WorldUp::Z),
        ..ImportOptions::default()
    };
    import_tum(&tum, &imported, &options).unwrap();
    let mut back = InMemoryData::from_dataset(&imported).unwrap();
    let mut original = InMemoryData::from_dataset(&ds).unwrap();
    // What the import cannot know: the capture's noise model; it estimates the point scatter
    // from the data instead. It should be about the capture's: depth noise at the median
    // depth and pose noise together.
    let estimate = back.noise.expect("a scatter estimated from the data");
    let truth = original.noise.unwrap();
    let depths: Vec<f32> = original
        .frames
        .iter()
        .flat_map(|f| f.points.iter().map(|p| p.distance(f.origin)))
        .collect();
    let mut sorted = depths.clone();
    sorted.sort_by(f32::total_cmp);
    let median = sorted[sorted.len() / 2];
    let true_sigma = usanet::sensor::SdfBias::from_noise(&truth, f64::from(median), 1.0)
        .unwrap()
        .sigma_c_m as f32;
    let est_sigma = estimate.depth.sigma0_m;
    assert!(
        est_sigma > 0.5 * true_sigma && est_sigma < 2.5 * true_sigma,
        "estimated scatter {est_sigma} m, the capture's {true_sigma} m at {median} m"
    );
    // Without the noise model the two data sets hold the same frames.
    original.noise = None;
    back.noise = None;
    assert_eq!(back.objects, original.objects);
    let (a, b) = (dir.path().join("map_a"), dir.path().join("map_b"));
    let (map_a, map_b) = (train(&original, &a, 300), train(&back, &b, 300));
    assert!(map_b.meta().noise.is_none());
    // The same traversability grid, and the same paths between camera positions of the scan.
    let (plan_a, plan_b) = (planner(&map_a), planner(&map_b));
    let (ga, gb) = (plan_a.grid(), plan_b.grid());
    assert_eq!((ga.width, ga.height), (gb.width, gb.height));
    assert!((ga.origin - gb.origin).length() < 1e-4);
    let same = ga.data.iter().zip(&gb.data).filter(|(a, b)| a == b).count();
    let free = ga.data.iter().filter(|o| !**o).count();
    assert!(free > 100, "{free} free cells");
    assert!(
        same as f32 >= 0.99 * ga.data.len() as f32,
        "{same} of {} cells agree",
        ga.data.len()
    );
    let xy = |i: usize| {
        let t = orig.frame(i).unwrap().world_from_camera;
        Vec2::new(t.translation.x, t.translation.y)
    };
    let mut planned = 0;
    let n = orig.len();
    let pairs: Vec<(usize, usize)> = (0..n)
        .flat_map(|s| (s + 1..n).map(move |g| (s, g)))
        .filter(|&(s, g)| (0.5..2.5).contains(&xy(s).distance(xy(g))))
        .take(30)
        .collect();
    for (s, g) in pairs {
        let (pa, pb) = (
            plan_a.plan(xy(s), &Goal::Point(xy(g))),
            plan_b.plan(xy(s), &Goal::Point(xy(g))),
        );
        match (&pa, &pb) {
            (Ok(pa), Ok(pb)) => {
                planned += 1;
                assert!(
                    (pa.length_m() - pb.length_m()).abs() <= 0.05 * pa.length_m() + 0.1,
                    "{} vs {}",
                    pa.length_m(),
                    pb.length_m()
                );
                for w in &pb.waypoints {
                    let d = pa
                        .waypoints
                        .windows(2)
                        .map(|s| segment_distance(*w, s[0], s[1]))
                        .fold(f32::INFINITY, f32::min);
                    assert!(d < 0.2, "waypoint {w} is {d} m off the capture map's path");
                }
            }
            (Err(_), Err(_)) => {}
            _ => panic!("one map plans, the other does not: {pa:?} vs {pb:?}"),
        }
    }
    assert!(
        planned >= 3,
        "{planned} pairs planned; {free} of {} cells free",
        ga.data.len()
    );
    // Without a mesh: the map's surface against the frames' measured depth. It explains the
    // frames with their own poses far better than the same frames moved 0.3 m forward.
    let frames: Vec<_> = (0..orig.len()).map(|i| orig.frame(i).unwrap()).collect();
    let intr = orig.manifest.intrinsics;
    let cfg = FrameEvalConfig::default();
    let good = evaluate_on_frames(&map_b, &frames, &intr, &cfg).unwrap();
    let moved: Vec<_> = frames
        .iter()
        .cloned()
        .map(|mut f| {
            let fwd = Vec3::from(f.world_from_camera.matrix3.x_axis);
            f.world_from_camera.translation += (fwd * 0.3).to_vec3a();
            f
        })
        .collect();
    let bad = evaluate_on_frames(&map_b, &moved, &intr, &cfg).unwrap();
    // (A 300-step map of a 64 x 48 scan: rough, but it tells right poses from wrong ones.)
    assert!(good.pixels > 500 && good.missed < 0.5, "{good:?}");
    assert!(good.depth_median_m < 0.2, "{good:?}");
    assert!(
        bad.depth_median_m > good.depth_median_m + 0.1,
        "{good:?} vs {bad:?}"
    );
    assert!(
        bad.depth_agreement < good.depth_agreement - 0.1,
        "{good:?} vs {bad:?}"
    );
    assert!(good.observed_area_m2.unwrap() > 2.0, "{good:?}");
}

fn segment_distance(p: Vec2, a: Vec2, b: Vec2) -> f32 {
    let ab = b - a;
    let t = if ab.length_squared() > 0.0 {
        ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + ab * t - p).length()
}

fn usanet() -> Command {
    Command::new(env!("CARGO_BIN_EXE_usanet"))
}

#[test]
fn cli_imports_trains_geometry_only_and_plans_from_the_map_folder() {
    let dir = tempfile::tempdir().unwrap();
    let ds = super::kitchen_dataset(dir.path(), 8, 64, 48);
    let r3d = dir.path().join("scan.r3d");
    let out = usanet()
        .arg("export")
        .arg("r3d")
        .arg(&ds)
        .arg("--out")
        .arg(&r3d)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let imported = dir.path().join("imported");
    let out = usanet()
        .args(["import", "r3d"])
        .arg(&r3d)
        .arg("--out")
        .arg(&imported)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("wrote 12 frames") && stderr.contains("pose check"),
        "{stderr}"
    );
    assert!(stderr.contains("geometry only"), "{stderr}");
    // Importing again without --force is refused; the first import stays.
    let again = usanet()
        .args(["import", "r3d"])
        .arg(&r3d)
        .arg("--out")
        .arg(&imported)
        .output()
        .unwrap();
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("already exists"));
    let config = dir.path().join("map.json");
    std::fs::write(
        &config,
        r#"{"hidden_width": 32, "samples_per_batch": 256, "contrastive_samples": 64,
            "frames_per_batch": 2, "points_per_frame": 256}"#,
    )
    .unwrap();
    let map = dir.path().join("map");
    let out = usanet()
        .arg("train")
        .arg(&imported)
        .arg("--out")
        .arg(&map)
        .arg("--config")
        .arg(&config)
        .args([
            "--steps",
            "30",
            "--encoder",
            "hashed",
            "--hold-out-every",
            "3",
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("no labelled objects"), "{stderr}");
    assert!(stderr.contains("estimated from the data"), "{stderr}");
    assert!(stderr.contains("holding out 4 frames"), "{stderr}");
    // Evaluation without a mesh: the held-out frames' depth, and coverage.
    let out = usanet()
        .args(["map", "eval"])
        .arg(&map)
        .args(["--encoder", "hashed", "--json"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["frames"], 4, "{v}");
    assert_eq!(v["compared"], "held-out frames", "{v}");
    assert!(
        v["depth_mae_m"].is_number() && v["observed_area_m2"].as_f64().unwrap() > 0.0,
        "{v}"
    );
    let f = DatasetReader::open(&imported).unwrap().frame(0).unwrap();
    let t = f.world_from_camera.translation;
    let out = usanet()
        .arg("plan")
        .arg(&map)
        .args([
            "--from",
            &format!("{},{}", t.x, t.y),
            "--to",
            &format!("{},{}", t.x + 0.3, t.y),
        ])
        .args(["--encoder", "hashed", "--json"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    // A 30-step map may not find a path; it must answer from the map folder either way.
    assert!(
        !stderr.contains("panicked") && !stderr.contains("loading the scene"),
        "{stderr}"
    );
}
