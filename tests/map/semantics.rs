//! Semantic targets (label and description), the contrastive band, negatives masked by target.

use usanet::embed::Embedder;
use usanet::map::{
    BiasTable, MapConfig, ObjectInfo, SemanticTarget, TrainingData, sample_batch, target_embeddings,
};
use usanet::scene::GroundTruth;

use super::{frames, hashed, room, small_config};

fn object(id: u32, label: &str, description: Option<&str>) -> ObjectInfo {
    ObjectInfo {
        instance_id: id,
        label: label.into(),
        description: description.map(String::from),
    }
}

fn unit(v: &[f32]) -> Vec<f32> {
    let n = v.iter().map(|x| x * x).sum::<f32>().sqrt();
    v.iter().map(|x| x / n).collect()
}

#[test]
fn label_and_description_targets_are_the_normalised_sum_and_shared_by_equal_texts() {
    let enc = hashed(64);
    let objects = [
        object(1, "floor", Some("the grey tile floor of the kitchen")),
        object(2, "floor", Some("the dark wood floor of the bedroom")),
        object(3, "nightstand", None),
        object(4, "nightstand", None),
        object(5, "floor", Some("the grey tile floor of the kitchen")),
    ];
    let (vectors, index) =
        target_embeddings(&objects, SemanticTarget::LabelAndDescription, &enc).unwrap();
    assert_eq!(index, vec![0, 1, 2, 2, 0]);
    assert_eq!(vectors.len(), 3);
    let e = |t: &str| unit(&enc.embed(t).unwrap());
    let (floor, kitchen) = (e("floor"), e("the grey tile floor of the kitchen"));
    let want = unit(
        &floor
            .iter()
            .zip(&kitchen)
            .map(|(a, b)| a + b)
            .collect::<Vec<_>>(),
    );
    for (a, b) in vectors[0].iter().zip(&want) {
        assert!((a - b).abs() < 1e-5);
    }
    let n = e("nightstand");
    assert!(vectors[2].iter().zip(&n).all(|(a, b)| (a - b).abs() < 1e-5));
    // The other settings: the label alone (both floors share it), the description alone.
    let (v, i) = target_embeddings(&objects, SemanticTarget::Label, &enc).unwrap();
    assert_eq!((v.len(), i), (2, vec![0, 0, 1, 1, 0]));
    let (v, i) = target_embeddings(&objects, SemanticTarget::Description, &enc).unwrap();
    assert_eq!(i, vec![0, 1, 2, 2, 0]);
    assert!(v[0].iter().zip(&kitchen).all(|(a, b)| (a - b).abs() < 1e-5));
}

#[test]
fn contrastive_samples_lie_in_the_band_in_front_of_surfaces() {
    let scene = room();
    let data = frames(&scene);
    let truth = GroundTruth::new(&scene).unwrap();
    let id = |id: u32| id - 1;
    let banded = MapConfig {
        contrastive_band_m: 0.05,
        bias_correction: usanet::map::BiasCorrection::Off,
        ..small_config(16)
    };
    let m = banded.contrastive_samples;
    let b = sample_batch(&data, &banded, 3, &BiasTable::none(), &id, None);
    let mut targets = Vec::new();
    for (p, t) in b.points[..m].iter().zip(&b.sdf_m[..m]) {
        let exact = truth.distance(*p).signed_distance_m;
        // Noise-free frames: the point is at most 5 cm along its ray in front of the surface.
        assert!((-1e-3..=0.05 + 1e-3).contains(&exact), "exact {exact}");
        // Its target is the nearest point of the (strided) batch cloud: near, not behind.
        assert!(*t >= 0.0 && *t < 0.25, "target {t}");
        targets.push(*t);
    }
    targets.sort_by(f32::total_cmp);
    assert!(targets[m / 2] < 0.1, "median target {}", targets[m / 2]);
    // Without the band the contrastive rows are ordinary ray samples, most of them far out.
    let uniform = MapConfig {
        contrastive_band_m: 0.0,
        ..banded.clone()
    };
    let u = sample_batch(&data, &uniform, 3, &BiasTable::none(), &id, None);
    let far = u.sdf_m[..m].iter().filter(|d| **d > 0.1).count();
    assert!(far > m / 2, "{far} of {m} beyond 10 cm");
    // The band is validated.
    let bad = MapConfig {
        contrastive_band_m: f32::NAN,
        ..banded
    };
    assert!(bad.validate().is_err());
    assert!(data.frame_count() > 0);
}
