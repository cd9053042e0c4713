//! The `estimated` SDF-bias correction measured on the data, checked against the actual
//! nearest-point error of a noisy plane with a known density.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use usanet::map::{
    InMemoryData, KdTree, MapConfig, ObjectInfo, PreparedFrame, SdfTargetSource, TrainedMap,
    Trainer,
};
use usanet::math::Vec3;
use usanet::sensor::{NoiseConfig, SdfBias};

use super::{hashed, small_config};

#[test]
fn estimated_correction_matches_the_error_of_a_noisy_plane() {
    // Four frames looking at a 4 x 4 m floor from 1.5 m up: 5000 points per m^2, each
    // scattered along the normal by the realsense sigma_C at the data's median depth.
    let noise = NoiseConfig::realsense();
    let origin = Vec3::new(2.0, 2.0, 1.5);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let flat: Vec<Vec3> = (0..80_000)
        .map(|_| Vec3::new(rng.random_range(0.0..4.0), rng.random_range(0.0..4.0), 0.0))
        .collect();
    let mut depths: Vec<f32> = flat.iter().map(|p| p.distance(origin)).collect();
    depths.sort_by(f32::total_cmp);
    let sigma = SdfBias::from_noise(&noise, f64::from(depths[depths.len() / 2]), 1.0)
        .unwrap()
        .sigma_c_m as f32;
    let points: Vec<Vec3> = flat
        .iter()
        .map(|p| *p + Vec3::Z * sigma * rng.sample::<f32, _>(StandardNormal))
        .collect();
    let frames = points
        .chunks(20_000)
        .map(|c| PreparedFrame {
            origin,
            points: c.to_vec(),
            instance_ids: vec![1; c.len()],
        })
        .collect();
    let data = InMemoryData {
        frames,
        objects: vec![ObjectInfo {
            instance_id: 1,
            label: "floor".into(),
            description: None,
            feature: None,
        }],
        noise: Some(noise),
        source: "noisy plane".into(),
    };
    let config = MapConfig {
        sdf_target: SdfTargetSource::Global,
        points_per_frame: 20_000,
        global_points_per_frame: 20_000,
        ..small_config(16)
    };
    let dir = tempfile::tempdir().unwrap();
    Trainer::new(config, &data, &hashed(16))
        .unwrap()
        .save(dir.path())
        .unwrap();
    let map = TrainedMap::load(dir.path(), Box::new(hashed(16))).unwrap();
    let estimate = map.meta().bias_estimate.expect("measured estimate");
    assert!((estimate.sigma_m / f64::from(sigma) - 1.0).abs() < 0.02);
    let density = estimate.points_per_m2;
    assert!((density / 5000.0 - 1.0).abs() < 0.1, "density {density}");
    // The actual error of nearest-point distances above the plane's middle.
    let tree = KdTree::new(&points);
    for d in [0.1f32, 0.3, 0.6] {
        let n = 400;
        let mean: f32 = (0..n)
            .map(|_| {
                let q = Vec3::new(rng.random_range(1.0..3.0), rng.random_range(1.0..3.0), d);
                tree.nearest(q).unwrap().1
            })
            .sum::<f32>()
            / n as f32;
        let actual = d - mean;
        let applied = map.bias().correction(mean);
        assert!(
            actual > 0.02 && (applied - actual).abs() < 0.008,
            "d {d}: actual underestimate {actual}, correction {applied}"
        );
    }
}

#[test]
fn checkpoints_from_before_the_measured_estimate_still_load() {
    // The metadata of a map saved by the previous release (session 2 demo map of the
    // apartment): no `bias_estimate`, none of the newer config fields.
    let old = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/map/fixtures/session2");
    let meta = usanet::map::CheckpointMeta::load(&old).unwrap();
    assert_eq!((meta.step, meta.objects.len()), (3000, 46));
    assert!(meta.bias_estimate.is_none());
    assert_eq!(meta.config.embedding_dim, 384);
    // A whole checkpoint written that way: weights of today, metadata without the new
    // fields. It loads, answers queries like the original, and falls back to the fixed
    // estimate of its time.
    let scene = super::room();
    let data = InMemoryData {
        noise: Some(NoiseConfig::realsense()),
        ..super::frames(&scene)
    };
    let dir = tempfile::tempdir().unwrap();
    let config = MapConfig {
        sdf_target: SdfTargetSource::Batch,
        ..small_config(16)
    };
    Trainer::new(config, &data, &hashed(16))
        .unwrap()
        .save(dir.path())
        .unwrap();
    let new = TrainedMap::load(dir.path(), Box::new(hashed(16))).unwrap();
    assert!(new.meta().bias_estimate.is_some());
    let path = dir.path().join(usanet::map::CHECKPOINT_META);
    let mut json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    json.as_object_mut().unwrap().remove("bias_estimate");
    let c = json["config"].as_object_mut().unwrap();
    for field in [
        "semantic_target",
        "contrastive_band_m",
        "final_lr_fraction",
        "global_points_per_frame",
    ] {
        assert!(c.remove(field).is_some(), "{field}");
    }
    std::fs::write(&path, serde_json::to_vec(&json).unwrap()).unwrap();
    let back = TrainedMap::load(dir.path(), Box::new(hashed(16))).unwrap();
    assert!(back.meta().bias_estimate.is_none());
    let pts: Vec<Vec3> = (0..20)
        .map(|i| Vec3::new(0.2 * i as f32, 1.5, 0.5))
        .collect();
    assert_eq!(back.try_sdf(&pts).unwrap(), new.try_sdf(&pts).unwrap());
    let fixed = SdfBias::from_noise(&NoiseConfig::realsense(), 2.0, 2000.0).unwrap();
    assert!(back.bias().correction(0.5) > 0.0);
    assert!(fixed.correction_m(0.5).unwrap() > 0.0);
}
