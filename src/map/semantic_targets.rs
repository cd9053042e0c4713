//! [`target_embeddings`]: what the map's embedding head is trained to predict on each object.

use crate::embed::Embedder;

use super::{MapError, ObjectInfo, SemanticTarget};

/// The distinct unit target embeddings of `objects` under `target` and, per object, the index
/// of its target among them (objects with the same texts share one, and are not each other's
/// contrastive negatives).
///
/// # Errors
/// The encoder's.
pub fn target_embeddings(
    objects: &[ObjectInfo],
    target: SemanticTarget,
    embedder: &dyn Embedder,
) -> Result<(Vec<Vec<f32>>, Vec<u32>), MapError> {
    let texts = |o: &ObjectInfo| -> (String, Option<String>) {
        match (target, &o.description) {
            (SemanticTarget::Label, _) | (_, None) => (o.label.clone(), None),
            (SemanticTarget::Description, Some(d)) => (d.clone(), None),
            (SemanticTarget::LabelAndDescription, Some(d)) => (o.label.clone(), Some(d.clone())),
        }
    };
    let mut distinct: Vec<(String, Option<String>)> = Vec::new();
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
    let firsts: Vec<&str> = distinct.iter().map(|d| d.0.as_str()).collect();
    let seconds: Vec<&str> = distinct.iter().filter_map(|d| d.1.as_deref()).collect();
    let mut first = embedder.embed_batch(&firsts)?.into_iter();
    let mut second = embedder.embed_batch(&seconds)?.into_iter();
    let unit = |v: Vec<f32>| {
        let n = v.iter().map(|x| x * x).sum::<f32>().sqrt().max(1e-12);
        v.into_iter().map(|x| x / n).collect::<Vec<f32>>()
    };
    let mut vectors = Vec::with_capacity(distinct.len());
    for d in &distinct {
        let a = unit(first.next().unwrap_or_default());
        let v = match d.1 {
            Some(_) => {
                let b = unit(second.next().unwrap_or_default());
                unit(a.iter().zip(&b).map(|(x, y)| x + y).collect())
            }
            None => a,
        };
        vectors.push(v);
    }
    Ok((vectors, index))
}
