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
        feature: None,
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
    // Pixels drawn alike (balanced draws favour objects seen in few pixels, whose strided
    // batch cloud is sparse: their targets are tested below).
    let banded = MapConfig {
        contrastive_band_m: 0.05,
        contrastive_balance: 1.0,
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

#[test]
fn affordance_targets_add_the_lexicon_texts_of_known_labels_only() {
    let enc = hashed(64);
    let objects = [
        object(1, "refrigerator", Some("a tall white refrigerator")),
        object(2, "espresso machine", None),
    ];
    let (v, i) = target_embeddings(
        &objects,
        SemanticTarget::LabelDescriptionAndAffordances,
        &enc,
    )
    .unwrap();
    assert_eq!(i, vec![0, 1]);
    let lexicon = usanet::map::AffordanceLexicon::shipped().unwrap();
    let texts = lexicon.texts("refrigerator");
    assert!(texts.len() >= 4);
    let e = |t: &str| unit(&enc.embed(t).unwrap());
    let mut sum = vec![0.0f32; 64];
    for t in ["refrigerator", "a tall white refrigerator"]
        .into_iter()
        .chain(texts.iter().map(String::as_str))
    {
        sum.iter_mut().zip(e(t)).for_each(|(s, x)| *s += x);
    }
    let want = unit(&sum);
    assert!(v[0].iter().zip(&want).all(|(a, b)| (a - b).abs() < 1e-5));
    // A label the lexicon does not know keeps its label (and description) alone.
    let plain = e("espresso machine");
    assert!(v[1].iter().zip(&plain).all(|(a, b)| (a - b).abs() < 1e-5));
}

/// The share of `queries` (JSON lines with `text` and `labels`) whose best-matching target
/// among one object per label has one of the query's labels.
fn text_ceiling(labels: &[&str], queries: &str, target: SemanticTarget, enc: &dyn Embedder) -> f32 {
    let objects: Vec<ObjectInfo> = labels
        .iter()
        .enumerate()
        .map(|(i, l)| object(i as u32 + 1, l, None))
        .collect();
    let (vectors, index) = target_embeddings(&objects, target, enc).unwrap();
    let (mut hits, mut total) = (0, 0);
    for line in queries.lines().filter(|l| l.starts_with('{')) {
        let q: serde_json::Value = serde_json::from_str(line).unwrap();
        let e = unit(&enc.embed(q["text"].as_str().unwrap()).unwrap());
        let best = (0..objects.len())
            .max_by(|&a, &b| {
                let s = |k: usize| -> f32 {
                    vectors[index[k] as usize]
                        .iter()
                        .zip(&e)
                        .map(|(x, y)| x * y)
                        .sum()
                };
                s(a).total_cmp(&s(b))
            })
            .unwrap();
        let want = q["labels"].as_array().unwrap();
        hits += usize::from(want.iter().any(|l| l == objects[best].label.as_str()));
        total += 1;
    }
    hits as f32 / total as f32
}

#[test]
fn affordance_targets_answer_held_out_paraphrases_that_labels_alone_miss() {
    let Some(minilm) = crate::embed::support::minilm() else {
        return;
    };
    // Every label of the generated apartments; the queries were written without the lexicon.
    let labels = [
        "armchair",
        "bathtub",
        "bed",
        "bicycle",
        "bookshelf",
        "cabinet",
        "closet",
        "coffee table",
        "computer",
        "desk",
        "dresser",
        "jacket",
        "kitchen counter",
        "lamp",
        "laundry basket",
        "microwave",
        "nightstand",
        "office chair",
        "ottoman",
        "potted plant",
        "refrigerator",
        "rug",
        "shoe rack",
        "side table",
        "sink",
        "sofa",
        "stove",
        "television",
        "toilet",
        "trash can",
        "tv stand",
        "wardrobe",
        "washbasin",
        "washing machine",
    ];
    let queries = include_str!("../../assets/queries/paraphrases-heldout.jsonl");
    let with = text_ceiling(
        &labels,
        queries,
        SemanticTarget::LabelDescriptionAndAffordances,
        minilm,
    );
    let without = text_ceiling(&labels, queries, SemanticTarget::Label, minilm);
    assert!(with >= 0.85, "with affordances {with:.3}");
    assert!(without < 0.75, "labels alone {without:.3}");
}

#[test]
fn balanced_contrastive_samples_give_small_objects_their_share() {
    let scene = room();
    let data = frames(&scene);
    let id = |id: u32| id - 1;
    let table = 5; // object index of id 6
    // The table's share of the scan's valid pixels.
    let (mut table_pixels, mut all) = (0usize, 0usize);
    for f in 0..data.frame_count() {
        let fr = data.frame(f);
        all += fr.points.len();
        table_pixels += fr.instance_ids[..fr.points.len()]
            .iter()
            .filter(|&&i| i == 6)
            .count();
    }
    let pixel_share = table_pixels as f32 / all as f32;
    let share = |balance: f32| {
        let config = MapConfig {
            contrastive_balance: balance,
            bias_correction: usanet::map::BiasCorrection::Off,
            ..small_config(16)
        };
        let m = config.contrastive_samples;
        let (mut hits, mut n) = (0, 0);
        let mut targets = Vec::new();
        for step in 0..40 {
            let b = sample_batch(&data, &config, step, &BiasTable::none(), &id, None);
            hits += b.object[..m].iter().filter(|&&o| o == table).count();
            targets.extend_from_slice(&b.sdf_m[..m]);
            n += m;
        }
        // However drawn, contrastive samples stay near surfaces.
        targets.sort_by(f32::total_cmp);
        assert!(targets[n / 2] < 0.1, "median target {}", targets[n / 2]);
        hits as f32 / n as f32
    };
    let (uniform_pixels, sqrt, uniform_objects) = (share(1.0), share(0.5), share(0.0));
    assert!(
        (uniform_pixels - pixel_share).abs() < 0.5 * pixel_share,
        "pixels alike: {uniform_pixels} against the scan's {pixel_share}"
    );
    assert!(
        uniform_pixels < sqrt && sqrt < uniform_objects,
        "{uniform_pixels} {sqrt} {uniform_objects}"
    );
    // Six objects at most in view: every object alike gives the table about a sixth or more.
    assert!(uniform_objects > 0.12, "{uniform_objects}");
    // The setting is checked.
    let bad = MapConfig {
        contrastive_balance: 1.5,
        ..small_config(16)
    };
    let e = bad.validate().unwrap_err().to_string();
    assert!(e.contains("contrastive_balance"), "{e}");
}
