//! USA-Net map: loss values, nearest-neighbour targets, checkpoints and resume, metrics, and a
//! tiny training run measured against the exact scene.

use burn::tensor::{Device, Tensor, TensorData};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use usanet::embed::{Hashed, HashedConfig};
use usanet::eval::{MapEvalConfig, evaluate_map, evaluate_map_ground_truth};
use usanet::map::{
    BiasTable, InMemoryData, KdTree, MapConfig, TrainedMap, Trainer, TrainingData,
    contrastive_mask, map_loss, one_hot, sample_batch, sdf_softmax_weights,
};
use usanet::math::Vec3;
use usanet::scene::{GroundTruth, Scene};

mod bias;
mod determinism;
mod gradient;
mod semantics;
mod train_run;

fn scalar(t: Tensor<1>) -> f64 {
    f64::from(t.into_data().try_into_vec_as::<f32>().unwrap()[0])
}

#[test]
fn loss_on_tiny_inputs_matches_hand_computation() {
    let dev = Device::flex();
    let t1 = |v: Vec<f32>| Tensor::<1>::from_data(TensorData::new(v.clone(), [v.len()]), &dev);
    let t2 = |v: Vec<f32>, r: usize| {
        let c = v.len() / r;
        Tensor::<2>::from_data(TensorData::new(v, [r, c]), &dev)
    };
    // SDF: pred (0.1, 0.3) vs target (0.0, 0.5): MSE = (0.01 + 0.04) / 2 = 0.025.
    // Embeddings (not normalised on input): p0 = (3, 3) -> cos 1/sqrt2 with both targets,
    // p1 = (0, 2) -> cos (0, 1). Targets t0 = (1, 0), t1 = (0, 1). Temperature 1.
    // CE0 = ln 2; CE1 = ln(1 + e^-1).
    // Weights: softmax(-|d| / 0.5) of (0, 0.5) = (1, e^-1) / (1 + e^-1).
    let (ce0, ce1) = (2f64.ln(), (1.0 + (-1f64).exp()).ln());
    let (w0, w1) = (
        1.0 / (1.0 + (-1f64).exp()),
        (-1f64).exp() / (1.0 + (-1f64).exp()),
    );
    let w = sdf_softmax_weights(&[0.0, 0.5], 0.5);
    assert!((f64::from(w[0]) - w0).abs() < 1e-6 && (f64::from(w[1]) - w1).abs() < 1e-6);
    let run = |objects: [u32; 2], sdf_w: f32, sem_w: f32| {
        map_loss(
            t1(vec![0.1, 0.3]),
            t1(vec![0.0, 0.5]),
            t2(vec![3.0, 3.0, 0.0, 2.0], 2),
            t2(vec![1.0, 0.0, 0.0, 1.0], 2),
            t2(contrastive_mask(&objects), 2),
            Tensor::<2>::eye(2, &dev),
            t1(w.clone()),
            1.0,
            sdf_w,
            sem_w,
        )
    };
    let l = run([0, 1], 1.0, 1.0);
    let want_sem = w0 * ce0 + w1 * ce1;
    assert!((scalar(l.sdf.clone()) - 0.025).abs() < 1e-6);
    assert!(
        (scalar(l.semantic.clone()) - want_sem).abs() < 1e-5,
        "{}",
        scalar(l.semantic)
    );
    assert!((scalar(l.total) - (0.025 + want_sem)).abs() < 1e-5);
    // Same object: the other sample is no negative, each row's CE is 0.
    let same = run([7, 7], 2.0, 0.5);
    assert!(scalar(same.semantic).abs() < 1e-6);
    assert!((scalar(same.total) - 0.05).abs() < 1e-6);
    assert_eq!(contrastive_mask(&[1, 2, 1])[2], -1.0e9);
    assert_eq!(contrastive_mask(&[1, 2, 1])[1], 0.0);
}

#[test]
fn vocabulary_negatives_tell_a_sample_from_classes_the_batch_did_not_draw() {
    let dev = Device::flex();
    let t1 = |v: Vec<f32>| Tensor::<1>::from_data(TensorData::new(v.clone(), [v.len()]), &dev);
    let t2 = |v: Vec<f32>, r: usize| {
        let c = v.len() / r;
        Tensor::<2>::from_data(TensorData::new(v, [r, c]), &dev)
    };
    // Two samples of class 0, p = (1, 1) / sqrt2 each; the vocabulary holds t0 = (1, 0),
    // t1 = (0, 1) and t2 = (-1, 0). Temperature 0.5, weights (0.5, 0.5).
    let pred = || t2(vec![1.0, 1.0, 1.0, 1.0], 2);
    let w = || t1(vec![0.5, 0.5]);
    let c = std::f64::consts::FRAC_1_SQRT_2 / 0.5;
    // Against the batch (the paper's loss) the batch holds one class: nothing to contrast.
    let batch = map_loss(
        t1(vec![0.0, 0.0]),
        t1(vec![0.0, 0.0]),
        pred(),
        t2(vec![1.0, 0.0, 1.0, 0.0], 2),
        t2(contrastive_mask(&[0, 0]), 2),
        Tensor::<2>::eye(2, &dev),
        w(),
        0.5,
        1.0,
        1.0,
    );
    assert!(scalar(batch.semantic).abs() < 1e-6);
    // Against the vocabulary: CE = -log(e^c / (e^c + e^c + e^-c)) per row.
    let positives = one_hot(&[0, 0], 3);
    assert_eq!(positives, vec![1.0, 0.0, 0.0, 1.0, 0.0, 0.0]);
    let vocab = map_loss(
        t1(vec![0.0, 0.0]),
        t1(vec![0.0, 0.0]),
        pred(),
        t2(vec![1.0, 0.0, 0.0, 1.0, -1.0, 0.0], 3),
        t2(vec![0.0; 6], 2),
        t2(positives, 2),
        w(),
        0.5,
        1.0,
        1.0,
    );
    let want = -(c - (2.0 * c.exp() + (-c).exp()).ln());
    let got = scalar(vocab.semantic);
    assert!((got - want).abs() < 1e-5, "{got} against {want}");
    // A target index past the vocabulary selects nothing instead of writing out of bounds.
    assert_eq!(one_hot(&[5], 2), vec![0.0, 0.0]);
}

#[test]
fn kd_tree_nearest_equals_brute_force() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    // Over 8192 points, so the parallel build path runs too.
    let mut pts: Vec<Vec3> = (0..20000)
        .map(|_| Vec3::new(rng.random(), rng.random(), rng.random::<f32>() * 0.1) * 5.0)
        .collect();
    // Duplicates and a plane of equal coordinates.
    pts.extend((0..50).map(|i| Vec3::new(i as f32 * 0.1, 1.0, 0.0)));
    pts.push(pts[0]);
    let tree = KdTree::new(&pts);
    for _ in 0..1000 {
        let q = Vec3::new(rng.random(), rng.random(), rng.random()) * 6.0 - Vec3::splat(0.5);
        let (i, d) = tree.nearest(q).unwrap();
        let best = pts
            .iter()
            .map(|p| p.distance(q))
            .fold(f32::INFINITY, f32::min);
        assert_eq!(d, pts[i].distance(q));
        assert!((d - best).abs() <= 1e-6, "kd {d} brute {best}");
    }
}

/// A 4 m x 3 m room (floor, four walls) with a table box: ids 1 floor, 2-5 walls, 6 table.
fn room() -> Scene {
    crate::common::scene_of_boxes(&[
        (
            "floor",
            Vec3::new(-0.1, -0.1, -0.1),
            Vec3::new(4.1, 3.1, 0.0),
        ),
        ("wall", Vec3::new(-0.1, -0.1, 0.0), Vec3::new(4.1, 0.0, 2.0)),
        ("wall", Vec3::new(-0.1, 3.0, 0.0), Vec3::new(4.1, 3.1, 2.0)),
        ("wall", Vec3::new(-0.1, 0.0, 0.0), Vec3::new(0.0, 3.0, 2.0)),
        ("wall", Vec3::new(4.0, 0.0, 0.0), Vec3::new(4.1, 3.0, 2.0)),
        ("table", Vec3::new(2.8, 1.8, 0.0), Vec3::new(3.6, 2.6, 0.75)),
    ])
}

/// Noise-free frames of `scene` from a ring of poses in the room.
fn frames(scene: &Scene) -> InMemoryData {
    crate::common::ring_frames(scene, &[(1.0, 1.0), (2.0, 1.5), (1.2, 2.2)])
}

fn small_config(dim: usize) -> MapConfig {
    MapConfig {
        hidden_width: 64,
        layers: 3,
        embedding_dim: dim,
        samples_per_batch: 512,
        contrastive_samples: 64,
        frames_per_batch: 4,
        points_per_frame: 512,
        learning_rate: 3e-3,
        checkpoint_every: 0,
        ..MapConfig::default()
    }
}

fn hashed(dim: usize) -> Hashed {
    HashedConfig {
        dim,
        ..HashedConfig::default()
    }
    .init()
    .unwrap()
}

#[test]
fn batch_targets_are_nearest_cloud_points() {
    let scene = room();
    let data = frames(&scene);
    let config = MapConfig {
        behind_fraction: 0.2,
        bias_correction: usanet::map::BiasCorrection::Off,
        ..small_config(16)
    };
    let map = |id: u32| id - 1;
    let batch = sample_batch(&data, &config, 5, &BiasTable::none(), &map, None);
    assert_eq!(batch.points.len(), 512);
    // Same (seed, step) => same batch; another step differs.
    assert_eq!(
        batch,
        sample_batch(&data, &config, 5, &BiasTable::none(), &map, None)
    );
    assert_ne!(
        batch,
        sample_batch(&data, &config, 6, &BiasTable::none(), &map, None)
    );
    // Brute force over every point of every frame is a lower bound on the batch target
    // (the batch cloud is a subset), and the exact surface distance is close to it.
    let all: Vec<Vec3> = (0..data.frame_count())
        .flat_map(|i| data.frame(i).points.clone())
        .collect();
    let truth = GroundTruth::new(&scene).unwrap();
    let negatives = batch.sdf_m.iter().filter(|d| **d < 0.0).count();
    assert!(
        negatives > 50 && negatives < 160,
        "{negatives} behind-surface samples"
    );
    for (p, d) in batch.points.iter().zip(&batch.sdf_m).take(200) {
        let brute = all
            .iter()
            .map(|q| q.distance(*p))
            .fold(f32::INFINITY, f32::min);
        assert!(
            d.abs() + 1e-6 >= brute,
            "target {d} below the all-frames minimum {brute}"
        );
        let exact = truth.distance(*p).distance_m();
        assert!(
            d.abs() + 1e-3 >= exact,
            "target {d} below the exact distance {exact}"
        );
    }
    // Constant correction shifts exactly the free-space targets.
    let shifted = sample_batch(&data, &config, 5, &BiasTable::constant(0.05), &map, None);
    for (a, b) in batch.sdf_m.iter().zip(&shifted.sdf_m) {
        let want = if *a < 0.0 { *a } else { a + 0.05 };
        assert!((b - want).abs() < 1e-6);
    }
}

#[test]
fn checkpoint_round_trip_and_resume_equal_uninterrupted_training() {
    let scene = room();
    let data = frames(&scene);
    let enc = hashed(32);
    let config = small_config(32);
    let dir = tempfile::tempdir().unwrap();
    let (full, half) = (dir.path().join("full"), dir.path().join("half"));

    let mut a = Trainer::new(config.clone(), &data, &enc).unwrap();
    let sa = a
        .train(&data, 6, &usanet::progress::Silent, Some(&full))
        .unwrap();

    let mut b = Trainer::new(config.clone(), &data, &enc).unwrap();
    b.train(&data, 3, &usanet::progress::Silent, Some(&half))
        .unwrap();
    drop(b);
    let mut c = Trainer::resume(&half, &data, &enc).unwrap();
    assert_eq!(c.step_count(), 3);
    let sc = c
        .train(&data, 6, &usanet::progress::Silent, Some(&half))
        .unwrap();
    assert_eq!(sc.len(), 3);
    for (x, y) in sa[3..].iter().zip(&sc) {
        assert_eq!(x.loss.to_bits(), y.loss.to_bits(), "step {}", x.step);
    }
    let pts: Vec<Vec3> = (0..50)
        .map(|i| Vec3::new(0.08 * i as f32, 1.5, 0.6))
        .collect();
    let ma = TrainedMap::load(&full, Box::new(hashed(32))).unwrap();
    let mc = TrainedMap::load(&half, Box::new(hashed(32))).unwrap();
    assert_eq!(ma.meta().step, 6);
    let (da, dc) = (ma.try_sdf(&pts).unwrap(), mc.try_sdf(&pts).unwrap());
    assert!(da.iter().zip(&dc).all(|(x, y)| x.to_bits() == y.to_bits()));
    // Same seed twice: bit-identical; another seed differs.
    let mut d = Trainer::new(config.clone(), &data, &enc).unwrap();
    let sd = d.train(&data, 2, &usanet::progress::Silent, None).unwrap();
    assert_eq!(sd[1].loss.to_bits(), sa[1].loss.to_bits());
    // Bad checkpoint: typed error naming the file.
    let err = TrainedMap::load(&dir.path().join("missing"), Box::new(hashed(32))).unwrap_err();
    assert!(err.to_string().contains("map.json"), "{err}");
    let err = TrainedMap::load(&full, Box::new(hashed(16))).unwrap_err();
    assert!(err.to_string().contains("embedding_dim"), "{err}");
}

/// The positional network resumes bit for bit too (its Adam moments are in `moments.bpk`,
/// beside the hash grid's), and a checkpoint without that file is a typed error naming it.
#[test]
fn positional_resume_equals_uninterrupted_training_and_needs_its_moments() {
    let scene = room();
    let data = frames(&scene);
    let enc = hashed(32);
    let config = MapConfig {
        encoding: usanet::map::EncodingConfig::default(),
        ..small_config(32)
    };
    let dir = tempfile::tempdir().unwrap();
    let (full, half) = (dir.path().join("full"), dir.path().join("half"));
    let mut a = Trainer::new(config.clone(), &data, &enc).unwrap();
    let sa = a
        .train(&data, 4, &usanet::progress::Silent, Some(&full))
        .unwrap();
    let mut b = Trainer::new(config.clone(), &data, &enc).unwrap();
    b.train(&data, 2, &usanet::progress::Silent, Some(&half))
        .unwrap();
    let mut c = Trainer::resume(&half, &data, &enc).unwrap();
    let sc = c.train(&data, 4, &usanet::progress::Silent, None).unwrap();
    for (x, y) in sa[2..].iter().zip(&sc) {
        assert_eq!(x.loss.to_bits(), y.loss.to_bits(), "step {}", x.step);
    }
    std::fs::remove_file(half.join(usanet::map::CHECKPOINT_MOMENTS)).unwrap();
    let err = Trainer::resume(&half, &data, &enc).unwrap_err();
    assert!(err.to_string().contains("moments.bpk"), "{err}");
}

#[test]
fn metrics_of_the_exact_field_are_perfect() {
    let scene = room();
    let config = MapEvalConfig {
        sdf_samples: 3000,
        surface_samples: 300,
        ..MapEvalConfig::default()
    };
    let r = evaluate_map_ground_truth(&scene, &config).unwrap();
    assert_eq!(r.sdf_mae_m, 0.0);
    assert_eq!(r.sdf_mae_near_m, 0.0);
    assert_eq!(r.nav_iou, 1.0);
    assert_eq!(r.nav_iou_uncorrected, Some(1.0));
    assert!(r.semantic_top1 > 0.97, "{r:?}");
    assert_eq!(r.label_hit_rate, 1.0);
    assert!(r.counts["nav_cells"] > 1000, "{r:?}");
    // The room is 4 x 3 m with a 0.8 x 0.8 m table at (2.8..3.6, 1.8..2.6). The planner's
    // rule (cell centre and corners 0.33 m clear; corners 0.05 m off the centre) keeps cells
    // whose centre is 0.38 m from the walls and from the table's sides: the free area is
    // (4 - 0.76) x (3 - 0.76) minus the table grown by 0.38 m (clipped by the walls'
    // margins: x 2.42..3.62, y 1.42..2.62) ~ 7.26 - 1.44 (corners rounded) ~ 5.9 m^2.
    let free = r.counts["nav_free_cells_truth"] as f32 * 0.01;
    assert!(free > 5.6 && free < 6.3, "{free} m^2 free, {r:?}");
}

#[test]
fn tiny_training_reduces_sdf_error_against_ground_truth() {
    let scene = room();
    let data = frames(&scene);
    let config = MapConfig {
        bias_correction: usanet::map::BiasCorrection::Off,
        ..small_config(32)
    };
    let dir = tempfile::tempdir().unwrap();
    let eval = MapEvalConfig {
        sdf_samples: 3000,
        surface_samples: 200,
        ..MapEvalConfig::default()
    };
    let enc = hashed(32);
    let mut t = Trainer::new(config, &data, &enc).unwrap();
    t.save(dir.path()).unwrap();
    let before = evaluate_map(
        &TrainedMap::load(dir.path(), Box::new(hashed(32))).unwrap(),
        &scene,
        &eval,
    )
    .unwrap();
    t.train(&data, 300, &usanet::progress::Silent, Some(dir.path()))
        .unwrap();
    let map = TrainedMap::load(dir.path(), Box::new(hashed(32))).unwrap();
    let after = evaluate_map(&map, &scene, &eval).unwrap();
    eprintln!("before {before:?}\nafter {after:?}");
    assert!(
        after.sdf_mae_m < 0.5 * before.sdf_mae_m && after.sdf_mae_m < 0.25,
        "SDF MAE {} -> {}",
        before.sdf_mae_m,
        after.sdf_mae_m
    );
    // The planner's grid over the map (its SDF and the scan's observed space) against the
    // exact one: the scan saw the whole room free, so that grid is at least as good as the
    // network's SDF alone.
    let planner = after
        .nav_iou_planner
        .expect("a learned map has a planner grid");
    eprintln!("nav IoU: SDF {} planner {planner}", after.nav_iou);
    assert!(
        planner >= after.nav_iou && planner > 0.8,
        "planner IoU {planner}, SDF IoU {}",
        after.nav_iou
    );
    assert!(after.counts["nav_free_cells_planner"] > 0);
    let q = map
        .try_similarity(&[Vec3::new(3.2, 2.2, 0.76)], "table")
        .unwrap();
    assert!(q[0].is_finite());
    assert_eq!(map.embedder().dim(), 32);
}
