//! User feature vectors as semantic targets: per-instance rows beside the label table and
//! per-pixel feature images, written as `.npy` the way a Python user would, imported, and
//! trained on; wrong files give typed errors naming the file.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use usanet::embed::{Embedder, HashedConfig};
use usanet::import::{ImportOptions, Semantics, WorldUp, export_tum, import_tum, write_npy};
use usanet::map::{BiasCorrection, InMemoryData, MapConfig, TrainedMap, Trainer};
use usanet::math::Vec3;
use usanet::sensor::DatasetReader;

fn hashed() -> Box<dyn Embedder> {
    Box::new(HashedConfig::default().init().unwrap())
}

fn unit(v: &[f32]) -> Vec<f32> {
    let n = v.iter().map(|x| x * x).sum::<f32>().sqrt();
    v.iter().map(|x| x / n).collect()
}

fn dot(a: &[f32], b: &[f32]) -> f32 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// A TUM export of a small kitchen capture, its per-frame instance-id masks, and the true
/// label of each instance id.
struct Scan {
    dir: tempfile::TempDir,
    orig: DatasetReader,
    tum: PathBuf,
    masks: PathBuf,
    labels: BTreeMap<u32, String>,
}

fn scan(frames: usize) -> Scan {
    let dir = tempfile::tempdir().unwrap();
    let ds = super::kitchen_dataset(dir.path(), frames, 64, 48);
    let orig = DatasetReader::open(&ds).unwrap();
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
    let labels = orig
        .manifest
        .objects
        .iter()
        .map(|o| (o.instance_id, o.label.clone()))
        .collect();
    Scan {
        dir,
        orig,
        tum,
        masks,
        labels,
    }
}

fn options(semantics: Semantics) -> ImportOptions {
    ImportOptions {
        semantics,
        world_up: Some(WorldUp::Z),
        ..ImportOptions::default()
    }
}

/// A label table that says nothing: `{"3": "object 3", ...}`. Only the features carry the
/// objects' identities.
fn neutral_labels(s: &Scan) -> PathBuf {
    let table: serde_json::Map<String, serde_json::Value> = s
        .labels
        .keys()
        .map(|id| (id.to_string(), format!("object {id}").into()))
        .collect();
    let path = s.dir.path().join("labels.json");
    std::fs::write(&path, serde_json::Value::Object(table).to_string()).unwrap();
    path
}

/// The `[N, D]` feature table whose row `id - 1` is the text embedding of instance `id`'s
/// true label (what a user's image model would give, ideally), and the unit embedding of
/// each label.
fn label_features(s: &Scan) -> (Vec<f32>, usize, BTreeMap<String, Vec<f32>>) {
    let enc = hashed();
    let rows = *s.labels.keys().max().unwrap() as usize;
    let d = enc.dim();
    let mut data = vec![0.0; rows * d];
    let mut by_label = BTreeMap::new();
    for (id, label) in &s.labels {
        let v = enc.embed_batch(&[label.as_str()]).unwrap().remove(0);
        data[(*id as usize - 1) * d..*id as usize * d].copy_from_slice(&v);
        by_label.insert(label.clone(), unit(&v));
    }
    (data, rows, by_label)
}

fn tiny_config() -> MapConfig {
    MapConfig {
        hidden_width: 32,
        layers: 2,
        samples_per_batch: 512,
        contrastive_samples: 128,
        frames_per_batch: 4,
        points_per_frame: 256,
        checkpoint_every: 0,
        bias_correction: BiasCorrection::Off,
        ..MapConfig::default()
    }
}

/// The share of labelled surface points of `data` whose predicted embedding is closest to the
/// query embedding of their true label (`label_of` maps the data's instance ids to the true
/// labels), among the unit embeddings `queries`.
fn query_accuracy(
    map: &TrainedMap,
    data: &InMemoryData,
    label_of: &dyn Fn(u32) -> Option<String>,
    queries: &BTreeMap<String, Vec<f32>>,
) -> (f32, usize) {
    let mut points: Vec<Vec3> = Vec::new();
    let mut truth: Vec<String> = Vec::new();
    for f in &data.frames {
        for (k, (p, id)) in f.points.iter().zip(&f.instance_ids).enumerate() {
            if k % 7 == 0
                && let Some(l) = label_of(*id)
            {
                points.push(*p);
                truth.push(l);
            }
        }
    }
    let predicted = map.embedding(&points).unwrap();
    let right = predicted
        .iter()
        .zip(&truth)
        .filter(|(e, t)| {
            let best = queries
                .iter()
                .max_by(|a, b| dot(e, a.1).total_cmp(&dot(e, b.1)))
                .unwrap();
            best.0 == *t
        })
        .count();
    (right as f32 / truth.len() as f32, truth.len())
}

#[test]
fn per_instance_features_are_the_semantic_targets_of_a_trained_map() {
    let s = scan(16);
    let labels = neutral_labels(&s);
    let (rows, n, queries) = label_features(&s);
    let d = rows.len() / n;
    let features = s.dir.path().join("masks/features.npy");
    write_npy(&features, &[n, d], &rows).unwrap();
    let out = s.dir.path().join("imported");
    let summary = import_tum(
        &s.tum,
        &out,
        &options(Semantics::Masks {
            dir: s.masks.clone(),
            labels,
            features: Some(features.clone()),
        }),
    )
    .unwrap();
    assert_eq!(summary.objects, s.labels.len());
    let back = DatasetReader::open(&out).unwrap();
    let record = back.manifest.import.as_ref().unwrap();
    assert_eq!(record.semantics, "masks+features");
    assert_eq!(record.features.as_deref(), Some(features.to_str().unwrap()));
    for o in &back.manifest.objects {
        let i = o.instance_id as usize - 1;
        assert_eq!(o.label, format!("object {}", o.instance_id));
        assert_eq!(o.feature.as_deref(), Some(&rows[i * d..(i + 1) * d]));
    }
    let data = InMemoryData::from_dataset(&out).unwrap();
    let map_dir = s.dir.path().join("map");
    let mut t = Trainer::new(tiny_config(), &data, hashed().as_ref()).unwrap();
    t.train(&data, 300, &usanet::progress::Silent, Some(&map_dir))
        .unwrap();
    let map = TrainedMap::load(&map_dir, hashed()).unwrap();
    // The labels say "object 3"; the true label's embedding finds the object only through
    // the features.
    let truth = |id: u32| s.labels.get(&id).cloned();
    let (accuracy, points) = query_accuracy(&map, &data, &truth, &queries);
    assert!(points > 1000, "{points} labelled points");
    assert!(
        accuracy > 0.8,
        "{accuracy:.3} of {points} points answer their label"
    );
    // The checkpoint keeps the features, so the map decodes to them.
    let stored = &map.meta().objects;
    assert!(stored.iter().all(|o| o.feature.is_some()));
}

#[test]
fn per_pixel_features_at_a_lower_resolution_become_feature_classes() {
    let s = scan(8);
    let (rows, _, queries) = label_features(&s);
    let d = HashedConfig::default().dim;
    let feats = s.dir.path().join("features");
    std::fs::create_dir(&feats).unwrap();
    // Half resolution: feature pixel (v, u) is the label embedding at depth pixel (2v, 2u).
    let (w, h) = (32usize, 24usize);
    for i in 0..s.orig.len() {
        let f = s.orig.frame(i).unwrap().frame;
        let mut img = vec![0.0f32; h * w * d];
        for v in 0..h {
            for u in 0..w {
                let id = f.instance_id[2 * v * f.width as usize + 2 * u] as usize;
                if id > 0 {
                    img[(v * w + u) * d..(v * w + u + 1) * d]
                        .copy_from_slice(&rows[(id - 1) * d..id * d]);
                }
            }
        }
        write_npy(&feats.join(format!("{i:06}.npy")), &[h, w, d], &img).unwrap();
    }
    let out = s.dir.path().join("imported");
    let sem = Semantics::PixelFeatures {
        dir: feats.clone(),
        max_classes: 256,
    };
    import_tum(&s.tum, &out, &options(sem)).unwrap();
    let back = DatasetReader::open(&out).unwrap();
    assert_eq!(
        back.manifest.import.as_ref().unwrap().semantics,
        "pixel-features"
    );
    // One class per distinct label seen (the floor of every frame is one class), each with
    // its label's embedding as the feature.
    let class_label: BTreeMap<u32, String> = back
        .manifest
        .objects
        .iter()
        .map(|o| {
            let f = unit(o.feature.as_ref().unwrap());
            let (label, v) = queries
                .iter()
                .max_by(|a, b| dot(&f, a.1).total_cmp(&dot(&f, b.1)))
                .unwrap();
            assert!(dot(&f, v) > 0.9999, "class {} is no label", o.instance_id);
            (o.instance_id, label.clone())
        })
        .collect();
    let mut seen: Vec<&String> = class_label.values().collect();
    seen.sort();
    seen.dedup();
    assert_eq!(seen.len(), class_label.len(), "one class per label");
    // The imported ids agree with the true labels (nearest upsampling moves the boundaries
    // by a pixel).
    let (mut agree, mut labelled) = (0, 0);
    for i in 0..s.orig.len() {
        let (o, b) = (s.orig.frame(i).unwrap(), back.frame(i).unwrap());
        for (a, c) in o.frame.instance_id.iter().zip(&b.frame.instance_id) {
            if *a > 0 {
                labelled += 1;
                agree += usize::from(class_label.get(c) == s.labels.get(a));
            }
        }
    }
    assert!(
        agree as f32 > 0.9 * labelled as f32,
        "{agree} of {labelled} pixels"
    );
    // Trained on them, the map answers the true labels' embeddings.
    let data = InMemoryData::from_dataset(&out).unwrap();
    let map_dir = s.dir.path().join("map");
    let mut t = Trainer::new(tiny_config(), &data, hashed().as_ref()).unwrap();
    t.train(&data, 300, &usanet::progress::Silent, Some(&map_dir))
        .unwrap();
    let map = TrainedMap::load(&map_dir, hashed()).unwrap();
    let truth = |id: u32| class_label.get(&id).cloned();
    let (accuracy, points) = query_accuracy(&map, &data, &truth, &queries);
    assert!(
        accuracy > 0.8,
        "{accuracy:.3} of {points} points answer their label"
    );
}

fn import_error(s: &Scan, semantics: Semantics, dim: Option<usize>) -> String {
    let out = s.dir.path().join("bad");
    let options = ImportOptions {
        feature_dim: dim,
        ..options(semantics)
    };
    import_tum(&s.tum, &out, &options).unwrap_err().to_string()
}

fn masks_with(s: &Scan, labels: &Path, features: &Path) -> Semantics {
    Semantics::Masks {
        dir: s.masks.clone(),
        labels: labels.to_path_buf(),
        features: Some(features.to_path_buf()),
    }
}

#[test]
fn wrong_feature_files_are_typed_errors_naming_the_file() {
    let s = scan(4);
    let labels = neutral_labels(&s);
    let (rows, n, _) = label_features(&s);
    let d = rows.len() / n;
    let f = s.dir.path().join("f.npy");
    let good = usanet::import::npy_bytes(&[n, d], &rows, &f).unwrap();
    let fname = f.display().to_string();
    // Truncated.
    std::fs::write(&f, &good[..good.len() - 3]).unwrap();
    let e = import_error(&s, masks_with(&s, &labels, &f), None);
    assert!(e.starts_with(&format!("{fname}: data: ")), "{e}");
    assert!(e.contains("truncated") || e.contains("needs"), "{e}");
    // float64.
    let end = 10 + u16::from_le_bytes([good[8], good[9]]) as usize;
    let header = String::from_utf8(good[10..end].to_vec()).unwrap();
    let f8 = [
        &good[..10],
        header.replace("<f4", "<f8").as_bytes(),
        &good[end..],
    ]
    .concat();
    std::fs::write(&f, f8).unwrap();
    let e = import_error(&s, masks_with(&s, &labels, &f), None);
    assert!(e.contains(&format!("{fname}: descr: dtype \"<f8\"")), "{e}");
    // Wrong rank, too few rows, the wrong D.
    write_npy(&f, &[rows.len()], &rows).unwrap();
    let e = import_error(&s, masks_with(&s, &labels, &f), None);
    assert!(
        e.contains(&format!("{fname}: shape: [{}]", rows.len())),
        "{e}"
    );
    write_npy(&f, &[n - 1, d], &rows[..(n - 1) * d]).unwrap();
    let e = import_error(&s, masks_with(&s, &labels, &f), None);
    assert!(
        e.contains(&format!("has no row for instance id {n}")),
        "{e}"
    );
    write_npy(&f, &[n, d], &rows).unwrap();
    let e = import_error(&s, masks_with(&s, &labels, &f), Some(512));
    assert!(
        e.contains(&format!(
            "{fname}: shape: feature dimension {d}, expected 512"
        )),
        "{e}"
    );
    // Per-pixel: a 2-D file, and a missing frame.
    let feats = s.dir.path().join("pixels");
    std::fs::create_dir(&feats).unwrap();
    for i in 0..s.orig.len() {
        write_npy(&feats.join(format!("{i:06}.npy")), &[n, d], &rows).unwrap();
    }
    let sem = || Semantics::PixelFeatures {
        dir: feats.clone(),
        max_classes: 16,
    };
    let e = import_error(&s, sem(), None);
    assert!(
        e.contains("000000.npy: shape: [") && e.contains("expected [H, W, D]"),
        "{e}"
    );
    std::fs::remove_file(feats.join("000000.npy")).unwrap();
    let e = import_error(&s, sem(), None);
    assert!(e.contains("features of frame 0: none of"), "{e}");
    // Training with features of another dimension than the encoder's names the data and D.
    let small: Vec<f32> = (0..n * 8).map(|i| 1.0 + i as f32).collect();
    write_npy(&f, &[n, 8], &small).unwrap();
    let out = s.dir.path().join("eight");
    import_tum(&s.tum, &out, &options(masks_with(&s, &labels, &f))).unwrap();
    let data = InMemoryData::from_dataset(&out).unwrap();
    let e = Trainer::new(tiny_config(), &data, hashed().as_ref())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains(out.to_str().unwrap())
            && e.contains("feature vector has 8 values, expected 384"),
        "{e}"
    );
}
