//! [`target_embeddings`]: what the map's embedding head is trained to predict on each object.

use crate::embed::Embedder;

use super::{AffordanceLexicon, MapError, ObjectInfo, SemanticTarget};

/// The distinct unit target embeddings of `objects` under `target` and, per object, the index
/// of its target among them (objects with the same texts share one, and are not each other's
/// contrastive negatives). A target is the normalised sum of the unit embeddings of its
/// texts: the label, the description, and with
/// [`SemanticTarget::LabelDescriptionAndAffordances`] the shipped [`AffordanceLexicon`]'s
/// texts of the label.
///
/// # Errors
/// The encoder's.
pub fn target_embeddings(
    objects: &[ObjectInfo],
    target: SemanticTarget,
    embedder: &dyn Embedder,
) -> Result<(Vec<Vec<f32>>, Vec<u32>), MapError> {
    let lexicon = match target {
        SemanticTarget::LabelDescriptionAndAffordances => AffordanceLexicon::shipped()?,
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
                .chain(lexicon.texts(&o.label).iter().cloned())
                .collect(),
        }
    };
    let mut distinct: Vec<Vec<String>> = Vec::new();
    let index: Vec<u32> = objects
        .iter()
        .map(|o| {
            let t = texts(o);
            let i = distinct.iter().position(|d| *d == t).unwrap_or_else(|| {
                distinct.push(t);
                distinct.len() - 1
            });
            i as u32
        })
        .collect();
    let mut all: Vec<&str> = distinct.iter().flatten().map(String::as_str).collect();
    all.sort_unstable();
    all.dedup();
    let embedded = embedder.embed_batch(&all)?;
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
        .map(|texts| {
            let mut sum: Vec<f32> = Vec::new();
            for v in texts.iter().filter_map(|t| unit_of.get(t.as_str())) {
                if sum.is_empty() {
                    sum = v.clone();
                } else {
                    sum.iter_mut().zip(v).for_each(|(s, x)| *s += x);
                }
            }
            unit(&sum)
        })
        .collect();
    Ok((vectors, index))
}
