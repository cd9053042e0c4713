//! [`Vocabulary`]: the targets a map's embeddings were trained towards, with their labels and
//! the keys queries are matched against.

use std::sync::Arc;

use crate::language::GoalResolver;

/// A field's semantic vocabulary: the unit target embeddings its points were trained
/// towards, with the label each stands for (several targets may share a label: objects with
/// different descriptions) and the unit key a query is matched against (the target's texts
/// and the [`AffordanceLexicon`](crate::map::AffordanceLexicon)'s texts of its label, so
/// that "somewhere to nap" finds the bed's target).
#[derive(Clone, Debug)]
pub struct Vocabulary {
    /// Per target, its label.
    pub labels: Vec<String>,
    /// Per target, its unit embedding.
    pub vectors: Vec<Vec<f32>>,
    /// Per target, the unit embedding queries are compared with.
    pub keys: Vec<Vec<f32>>,
    /// The goal resolver over the vocabulary's labels (the one every interface resolves text
    /// with, [`crate::language`]); [`Self::decode_text`] uses it when present.
    pub resolver: Option<Arc<GoalResolver>>,
}

impl Vocabulary {
    /// The label whose key is nearest (cosine) to `query_embedding`; `None` for an empty
    /// vocabulary.
    pub fn decode(&self, query_embedding: &[f32]) -> Option<&str> {
        self.decode_index(query_embedding)
            .map(|k| self.labels[k].as_str())
    }

    /// The label `text` (whose embedding is `query_embedding`) means: the resolver's best
    /// label when the vocabulary has one, else [`Self::decode`]'s.
    pub fn decode_text(&self, text: &str, query_embedding: &[f32]) -> Option<&str> {
        self.decode_text_index(text, query_embedding)
            .map(|k| self.labels[k].as_str())
    }

    /// The target [`Self::decode_text`] picks: of the resolved label's targets, the one whose
    /// key is nearest to `query_embedding`.
    pub fn decode_text_index(&self, text: &str, query_embedding: &[f32]) -> Option<usize> {
        let Some(resolver) = &self.resolver else {
            return self.decode_index(query_embedding);
        };
        let ranking = resolver.rank_embedded(text, query_embedding);
        let label = &ranking.first()?.label;
        self.nearest_key(query_embedding, |k| self.labels[k] == *label)
            .or_else(|| self.decode_index(query_embedding))
    }

    /// The target whose key is nearest (cosine) to `query_embedding`.
    pub fn decode_index(&self, query_embedding: &[f32]) -> Option<usize> {
        self.nearest_key(query_embedding, |_| true)
    }

    /// Of the targets `keep` accepts, the one whose key is nearest (cosine) to
    /// `query_embedding` (ties: the first).
    fn nearest_key(&self, query_embedding: &[f32], keep: impl Fn(usize) -> bool) -> Option<usize> {
        let n = query_embedding
            .iter()
            .map(|x| x * x)
            .sum::<f32>()
            .sqrt()
            .max(1e-12);
        self.keys
            .iter()
            .enumerate()
            .filter(|(k, _)| keep(*k))
            .map(|(k, t)| {
                let dot: f32 = t.iter().zip(query_embedding).map(|(a, b)| a * b).sum();
                (dot / n, k)
            })
            .max_by(|a, b| a.0.total_cmp(&b.0).then(b.1.cmp(&a.1)))
            .map(|(_, k)| k)
    }

    /// Per point of `scores` (row-major, one score per target), how much better its best
    /// target of `label` scores than its best target of any other label: positive where the
    /// point is classified as `label`.
    pub fn margins(&self, scores: &[f32], label: &str) -> Vec<f32> {
        let v = self.vectors.len().max(1);
        scores
            .chunks(v)
            .map(|row| {
                let (mut inside, mut outside) = (f32::NEG_INFINITY, f32::NEG_INFINITY);
                for (s, l) in row.iter().zip(&self.labels) {
                    if l == label {
                        inside = inside.max(*s);
                    } else {
                        outside = outside.max(*s);
                    }
                }
                if outside.is_finite() {
                    inside - outside
                } else {
                    inside
                }
            })
            .collect()
    }
}
