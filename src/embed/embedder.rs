//! The [`Embedder`] trait: text in, unit vector out.

use super::EmbedError;

/// A text encoder mapping each text to a unit-length `f32` vector of [`dim`](Embedder::dim)
/// components, so that the dot product of two outputs is their cosine similarity.
///
/// Implementations are deterministic (the same text always gives the same vector) and can be
/// shared between threads.
pub trait Embedder: Send + Sync {
    /// Number of components of every output vector.
    fn dim(&self) -> usize;

    /// Embeds a batch of texts.
    ///
    /// # Shapes
    /// - output: `texts.len()` vectors of `self.dim()` components, in input order, each with
    ///   L2 norm 1.
    fn embed_batch(&self, texts: &[&str]) -> Result<Vec<Vec<f32>>, EmbedError>;

    /// Embeds one text (a batch of one).
    fn embed(&self, text: &str) -> Result<Vec<f32>, EmbedError> {
        let mut out = self.embed_batch(&[text])?;
        out.pop().ok_or_else(|| EmbedError::Readback {
            message: "encoder returned no vector for a batch of one".into(),
        })
    }
}

impl<E: Embedder + ?Sized> Embedder for Box<E> {
    fn dim(&self) -> usize {
        (**self).dim()
    }

    fn embed_batch(&self, texts: &[&str]) -> Result<Vec<Vec<f32>>, EmbedError> {
        (**self).embed_batch(texts)
    }
}

impl<E: Embedder + ?Sized> Embedder for std::sync::Arc<E> {
    fn dim(&self) -> usize {
        (**self).dim()
    }

    fn embed_batch(&self, texts: &[&str]) -> Result<Vec<Vec<f32>>, EmbedError> {
        (**self).embed_batch(texts)
    }
}

/// Cosine similarity of two vectors of equal length (their dot product divided by both norms;
/// 0 when either is the zero vector).
pub fn cosine_similarity(a: &[f32], b: &[f32]) -> f32 {
    let (mut dot, mut na, mut nb) = (0.0f64, 0.0f64, 0.0f64);
    for (&x, &y) in a.iter().zip(b) {
        dot += f64::from(x) * f64::from(y);
        na += f64::from(x) * f64::from(x);
        nb += f64::from(y) * f64::from(y);
    }
    if na == 0.0 || nb == 0.0 {
        return 0.0;
    }
    (dot / (na.sqrt() * nb.sqrt())) as f32
}

/// Ranks `labels` by cosine similarity to `query`, best first.
///
/// Returns `(index into labels, similarity)` pairs; ties keep input order.
pub fn rank_by_similarity(
    embedder: &dyn Embedder,
    query: &str,
    labels: &[&str],
) -> Result<Vec<(usize, f32)>, EmbedError> {
    let q = embedder.embed(query)?;
    let vectors = embedder.embed_batch(labels)?;
    let mut scored: Vec<(usize, f32)> = vectors
        .iter()
        .enumerate()
        .map(|(i, v)| (i, cosine_similarity(&q, v)))
        .collect();
    scored.sort_by(|a, b| b.1.total_cmp(&a.1));
    Ok(scored)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cosine_of_known_vectors() {
        assert!((cosine_similarity(&[1.0, 0.0], &[0.0, 2.0])).abs() < 1e-7);
        assert!((cosine_similarity(&[1.0, 1.0], &[2.0, 2.0]) - 1.0).abs() < 1e-7);
        assert!(
            (cosine_similarity(&[1.0, 0.0], &[1.0, 1.0]) - std::f32::consts::FRAC_1_SQRT_2).abs()
                < 1e-7
        );
        assert_eq!(cosine_similarity(&[0.0, 0.0], &[1.0, 1.0]), 0.0);
    }
}
