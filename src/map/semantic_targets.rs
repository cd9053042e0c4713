//! [`target_embeddings`]: what the map's embedding head is trained to predict on each object.

use crate::embed::Embedder;

use crate::language::AffordanceLexicon;

use super::{MapError, ObjectInfo, SemanticTarget};

/// The distinct unit target embeddings of `objects` under `target` and, per object, the index
/// of its target among them (objects with the same texts share one, and are not each other's
/// contrastive negatives). A target is the normalised sum of the unit embeddings of its
/// texts: the label, the description, and with
/// [`SemanticTarget::LabelDescriptionAndAffordances`] the shipped [`AffordanceLexicon`]'s
/// texts of the label. An object with a [`ObjectInfo::feature`] (user features of an
/// imported scan) has that vector, normalised, as its target instead, whatever `target`;
/// objects with the same feature share it.
///
/// # Errors
/// The encoder's; [`MapError::Data`] for a feature vector whose length is not the encoder's
/// dimension, or that is zero or not finite.
pub fn target_embeddings(
    objects: &[ObjectInfo],
    target: SemanticTarget,
    embedder: &dyn Embedder,
) -> Result<(Vec<Vec<f32>>, Vec<u32>), MapError> {
    let lexicon = match target {
        SemanticTarget::LabelDescriptionAndAffordances => {
            AffordanceLexicon::shipped().map_err(|e| MapError::Data {
                message: e.to_string(),
            })?
        }
        _ => AffordanceLexicon::default(),
    };
    let texts = |o: &ObjectInfo| -> Vec<String> {
        let label = o.label.clone();
        match (target, &o.description) {
            (SemanticTarget::Label, _) | (SemanticTarget::Description, None) => vec![label],
            (SemanticTarget::Description, Some(d)) => vec![d.clone()],
            (SemanticTarget::LabelAndDescription, d) => {
                std::iter::once(label).chain(d.clone()).collect()
            }
            (SemanticTarget::LabelDescriptionAndAffordances, d) => std::iter::once(label)
                .chain(d.clone())
                .chain(lexicon.texts(&o.label))
                .collect(),
        }
    };
    let dim = embedder.dim();
    for o in objects {
        if let Some(f) = &o.feature {
            if f.len() != dim {
                return Err(MapError::Data {
                    message: format!(
                        "object {} ({}): its feature vector has {} values, expected {dim} \
                         (the map's text-embedding dimension, embedding_dim); the features \
                         must come from a model with {dim}-dimensional embeddings",
                        o.instance_id,
                        o.label,
                        f.len()
                    ),
                });
            }
            if !f.iter().all(|x| x.is_finite()) || f.iter().all(|&x| x == 0.0) {
                return Err(MapError::Data {
                    message: format!(
                        "object {} ({}): its feature vector is zero or not finite",
                        o.instance_id, o.label
                    ),
                });
            }
        }
    }
    /// What an object's target is made from.
    #[derive(PartialEq)]
    enum Key {
        Texts(Vec<String>),
        Feature(Vec<u32>),
    }
    let key = |o: &ObjectInfo| match &o.feature {
        Some(f) => Key::Feature(f.iter().map(|x| x.to_bits()).collect()),
        None => Key::Texts(texts(o)),
    };
    let mut distinct: Vec<Key> = Vec::new();
    let mut first: Vec<usize> = Vec::new();
    let index: Vec<u32> = objects
        .iter()
        .enumerate()
        .map(|(n, o)| {
            let k = key(o);
            let i = distinct.iter().position(|d| *d == k).unwrap_or_else(|| {
                distinct.push(k);
                first.push(n);
                distinct.len() - 1
            });
            i as u32
        })
        .collect();
    let mut all: Vec<&str> = distinct
        .iter()
        .filter_map(|k| match k {
            Key::Texts(t) => Some(t),
            Key::Feature(_) => None,
        })
        .flatten()
        .map(String::as_str)
        .collect();
    all.sort_unstable();
    all.dedup();
    let embedded = if all.is_empty() {
        Vec::new()
    } else {
        embedder.embed_batch(&all)?
    };
    let unit = |v: &[f32]| {
        let n = v.iter().map(|x| x * x).sum::<f32>().sqrt().max(1e-12);
        v.iter().map(|x| x / n).collect::<Vec<f32>>()
    };
    let unit_of: std::collections::HashMap<&str, Vec<f32>> = all
        .iter()
        .zip(&embedded)
        .map(|(t, v)| (*t, unit(v)))
        .collect();
    let vectors = distinct
        .iter()
        .zip(&first)
        .map(|(key, &n)| match key {
            Key::Feature(_) => unit(objects[n].feature.as_deref().unwrap_or_default()),
            Key::Texts(texts) => {
                let mut sum: Vec<f32> = Vec::new();
                for v in texts.iter().filter_map(|t| unit_of.get(t.as_str())) {
                    if sum.is_empty() {
                        sum = v.clone();
                    } else {
                        sum.iter_mut().zip(v).for_each(|(s, x)| *s += x);
                    }
                }
                unit(&sum)
            }
        })
        .collect();
    Ok((vectors, index))
}
