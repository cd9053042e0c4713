//! MiniLM against sentence-transformers' reference vectors, and ranking.

use usanet::embed::{Embedder, cosine_similarity, rank_by_similarity};

use super::support::{Case, Golden, minilm, shared_dir};

fn golden() -> Option<Golden> {
    let Some(shared) = shared_dir() else {
        eprintln!("SKIPPED: ../shared is absent (golden embeddings live there)");
        return None;
    };
    let path = shared.join("golden/minilm_embeddings.json");
    let text = std::fs::read_to_string(&path).unwrap();
    Some(serde_json::from_str(&text).unwrap())
}

const MIN_COSINE: f32 = 0.99999;

fn check(name: &str, cases: &[Case], got: &[Vec<f32>]) {
    assert_eq!(got.len(), cases.len());
    let mut worst = (f32::INFINITY, "");
    let mut max_abs = 0.0f32;
    for (case, v) in cases.iter().zip(got) {
        assert_eq!(v.len(), case.embedding.len(), "{:?}: dimension", case.text);
        let c = cosine_similarity(v, &case.embedding);
        for (a, b) in v.iter().zip(&case.embedding) {
            max_abs = max_abs.max((a - b).abs());
        }
        if c < worst.0 {
            worst = (c, case.text.as_str());
        }
        assert!(
            c >= MIN_COSINE,
            "{name}: {:?}: cosine {c} < {MIN_COSINE}",
            case.text
        );
        let norm: f32 = v.iter().map(|x| x * x).sum::<f32>().sqrt();
        assert!((norm - 1.0).abs() < 1e-5, "{:?}: norm {norm}", case.text);
    }
    eprintln!(
        "{name}: worst cosine {} for {:?}; largest component difference {max_abs:e}",
        worst.0, worst.1
    );
}

#[test]
fn golden_file_describes_our_model() {
    let Some(g) = golden() else { return };
    assert_eq!(
        g.model_safetensors_sha256,
        usanet::embed::ModelSource::default().weights_sha256
    );
    assert_eq!(
        g.max_seq_length,
        usanet::embed::MiniLmConfig::default().max_seq_len
    );
    assert_eq!(g.cases.len(), 27);
    assert!(g.cases.iter().any(|c| c.text.is_empty()));
    assert!(g.cases.iter().any(|c| c.text.chars().count() >= 300));
}

#[test]
fn minilm_reproduces_golden_vectors_one_by_one() {
    let (Some(g), Some(model)) = (golden(), minilm()) else {
        return;
    };
    let got: Vec<Vec<f32>> = g
        .cases
        .iter()
        .map(|c| model.embed(&c.text).unwrap())
        .collect();
    check("one by one", &g.cases, &got);
}

#[test]
fn minilm_reproduces_golden_vectors_in_one_padded_batch() {
    let (Some(g), Some(model)) = (golden(), minilm()) else {
        return;
    };
    let texts: Vec<&str> = g.cases.iter().map(|c| c.text.as_str()).collect();
    let got = model.embed_batch(&texts).unwrap();
    check("one batch", &g.cases, &got);
}

#[test]
fn wash_dishes_ranks_kitchen_sink_first() {
    let Some(model) = minilm() else { return };
    let labels = [
        "fridge",
        "refrigerator",
        "kitchen sink",
        "sofa",
        "couch",
        "chair",
        "closet",
        "jacket",
        "bed",
        "television",
    ];
    let ranked = rank_by_similarity(model, "where I can wash dishes", &labels).unwrap();
    let order: Vec<&str> = ranked.iter().map(|&(i, _)| labels[i]).collect();
    assert_eq!(order[0], "kitchen sink", "ranking: {ranked:?} {order:?}");
    // Meaning, not spelling: synonyms are each other's nearest labels.
    let nearest = |q: &str| {
        let r = rank_by_similarity(model, q, &labels).unwrap();
        labels[r.iter().find(|&&(i, _)| labels[i] != q).unwrap().0]
    };
    assert_eq!(nearest("sofa"), "couch");
    assert_eq!(nearest("fridge"), "refrigerator");
    let jackets = nearest("jackets hanging in the closet");
    assert!(["closet", "jacket"].contains(&jackets), "{jackets}");
}

/// Same text, same bits; a text's vector barely depends on the batch it was padded in.
#[test]
fn minilm_is_deterministic_and_batch_independent() {
    let (Some(g), Some(model)) = (golden(), minilm()) else {
        return;
    };
    let texts: Vec<&str> = g.cases.iter().map(|c| c.text.as_str()).collect();
    let batch = model.embed_batch(&texts).unwrap();
    assert_eq!(model.embed_batch(&texts).unwrap(), batch, "two runs differ");
    for (t, b) in texts.iter().zip(&batch) {
        let single = model.embed(t).unwrap();
        let d = single
            .iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f32::max);
        assert!(d < 1e-6, "{t:?}: batched and single vectors differ by {d}");
    }
}

/// Long inputs are cut at 256 tokens ([CLS] + 254 word pieces + [SEP]), as
/// sentence-transformers does: anything past the 254th piece cannot change the vector.
#[test]
fn minilm_truncates_at_256_tokens() {
    let Some(model) = minilm() else { return };
    let words = |n: usize| vec!["chair"; n].join(" ");
    let cut = model.embed(&words(254)).unwrap();
    assert_eq!(
        model.embed(&format!("{} sofa bed", words(254))).unwrap(),
        cut
    );
    assert_eq!(model.embed(&words(400)).unwrap(), cut);
    let shorter = model.embed(&format!("{} sofa bed", words(250))).unwrap();
    assert!(
        cosine_similarity(&shorter, &cut) < 0.99999,
        "text before the cut must count"
    );
}

/// Splitting into batches of at most `max_batch` (after grouping by length) keeps the
/// golden agreement.
#[test]
fn minilm_small_batches_match_golden() {
    let (Some(g), Some(_)) = (golden(), minilm()) else {
        return;
    };
    let files = usanet::embed::ModelFiles::locate().unwrap();
    let config = usanet::embed::MiniLmConfig {
        max_batch: 4,
        ..Default::default()
    };
    let model = usanet::embed::MiniLm::load(&files, &config).unwrap();
    let texts: Vec<&str> = g.cases.iter().map(|c| c.text.as_str()).collect();
    check(
        "batches of 4",
        &g.cases,
        &model.embed_batch(&texts).unwrap(),
    );
}
