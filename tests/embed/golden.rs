//! MiniLM against sentence-transformers' reference vectors, and ranking.

use serde::Deserialize;
use usanet::embed::{Embedder, cosine_similarity, rank_by_similarity};

use super::support::{minilm, shared_dir};

#[derive(Deserialize)]
struct Golden {
    model_safetensors_sha256: String,
    max_seq_length: usize,
    cases: Vec<Case>,
}

#[derive(Deserialize)]
struct Case {
    text: String,
    embedding: Vec<f32>,
}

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
    for (case, v) in cases.iter().zip(got) {
        assert_eq!(v.len(), case.embedding.len(), "{:?}: dimension", case.text);
        let c = cosine_similarity(v, &case.embedding);
        if c < worst.0 {
            worst = (c, case.text.as_str());
        }
        assert!(c >= MIN_COSINE, "{name}: {:?}: cosine {c} < {MIN_COSINE}", case.text);
        let norm: f32 = v.iter().map(|x| x * x).sum::<f32>().sqrt();
        assert!((norm - 1.0).abs() < 1e-5, "{:?}: norm {norm}", case.text);
    }
    eprintln!("{name}: worst cosine {} for {:?}", worst.0, worst.1);
}

#[test]
fn golden_file_describes_our_model() {
    let Some(g) = golden() else { return };
    assert_eq!(g.model_safetensors_sha256, usanet::embed::ModelSource::default().weights_sha256);
    assert_eq!(g.max_seq_length, usanet::embed::MiniLmConfig::default().max_seq_len);
    assert_eq!(g.cases.len(), 27);
    assert!(g.cases.iter().any(|c| c.text.is_empty()));
    assert!(g.cases.iter().any(|c| c.text.chars().count() >= 300));
}

#[test]
fn minilm_reproduces_golden_vectors_one_by_one() {
    let (Some(g), Some(model)) = (golden(), minilm()) else { return };
    let got: Vec<Vec<f32>> = g.cases.iter().map(|c| model.embed(&c.text).unwrap()).collect();
    check("one by one", &g.cases, &got);
}

#[test]
fn minilm_reproduces_golden_vectors_in_one_padded_batch() {
    let (Some(g), Some(model)) = (golden(), minilm()) else { return };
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
