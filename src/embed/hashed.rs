//! [`Hashed`]: a weight-free character n-gram hashing encoder.
//!
//! **Fallback only.** It captures spelling, not meaning ("sofa" and "couch" share nothing), so
//! it is meant for tests and for running without the MiniLM model files — and only when asked
//! for explicitly (`{"type": "hashed"}` or `usanet embed --hashed`); nothing switches to it on
//! its own.

use serde::{Deserialize, Serialize};

use super::{EmbedError, Embedder};

/// Settings of the [`Hashed`] encoder.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HashedConfig {
    /// Output dimension. Default 384 (the same as MiniLM, so the two can be swapped).
    pub dim: usize,
    /// Shortest character n-gram, counting the `<` and `>` word-boundary marks. Default 3.
    pub min_n: usize,
    /// Longest character n-gram. Default 5.
    pub max_n: usize,
}

impl Default for HashedConfig {
    fn default() -> Self {
        Self {
            dim: 384,
            min_n: 3,
            max_n: 5,
        }
    }
}

impl HashedConfig {
    /// Checks the settings and builds the encoder.
    pub fn init(&self) -> Result<Hashed, EmbedError> {
        if self.dim == 0 {
            return Err(EmbedError::InvalidConfig {
                field: "dim",
                message: "must be at least 1".into(),
            });
        }
        if self.min_n == 0 || self.min_n > self.max_n {
            return Err(EmbedError::InvalidConfig {
                field: "min_n",
                message: format!(
                    "need 1 <= min_n <= max_n, got min_n = {}, max_n = {}",
                    self.min_n, self.max_n
                ),
            });
        }
        Ok(Hashed {
            config: self.clone(),
        })
    }
}

/// Character n-gram hashing encoder (fastText-style features, no weights).
///
/// A text is lower-cased and split into words at every character that is not alphanumeric.
/// Each word `w` contributes the whole token `<w>` and every character n-gram of `<w>` with
/// `min_n <= n <= max_n`; a text without words contributes the single token `<>`. Each
/// feature adds 1 to component `fnv1a64(feature) % dim`; the counts are L2-normalised.
/// Deterministic across runs, platforms and thread counts.
#[derive(Debug, Clone)]
pub struct Hashed {
    config: HashedConfig,
}

impl Hashed {
    /// The features of `text` (see the type's documentation), in order of appearance.
    pub fn features(&self, text: &str) -> Vec<String> {
        let lower = text.to_lowercase();
        let mut features = Vec::new();
        for word in lower
            .split(|c: char| !c.is_alphanumeric())
            .filter(|w| !w.is_empty())
        {
            let marked: Vec<char> = std::iter::once('<')
                .chain(word.chars())
                .chain(std::iter::once('>'))
                .collect();
            features.push(marked.iter().collect());
            for n in self.config.min_n..=self.config.max_n {
                // The whole token was pushed above; skip the n-gram equal to it.
                if n >= marked.len() {
                    break;
                }
                for gram in marked.windows(n) {
                    features.push(gram.iter().collect());
                }
            }
        }
        if features.is_empty() {
            features.push("<>".to_string());
        }
        features
    }

    fn embed_one(&self, text: &str) -> Vec<f32> {
        let dim = self.config.dim;
        let mut counts = vec![0.0f64; dim];
        for feature in self.features(text) {
            // u64 -> usize is lossless after the modulo by a usize.
            let bucket = (fnv1a64(feature.as_bytes()) % dim as u64) as usize;
            counts[bucket] += 1.0;
        }
        // At least one feature was counted, so the norm is >= 1.
        let norm = counts.iter().map(|c| c * c).sum::<f64>().sqrt();
        counts.iter().map(|c| (c / norm) as f32).collect()
    }
}

impl Embedder for Hashed {
    fn dim(&self) -> usize {
        self.config.dim
    }

    fn embed_batch(&self, texts: &[&str]) -> Result<Vec<Vec<f32>>, EmbedError> {
        Ok(texts.iter().map(|t| self.embed_one(t)).collect())
    }
}

/// 64-bit FNV-1a hash (stable across platforms and releases, unlike `std`'s hasher).
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        hash ^= u64::from(b);
        hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
    }
    hash
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::embed::cosine_similarity;
    use std::collections::HashMap;

    #[test]
    fn fnv_reference_values() {
        // Published FNV-1a 64 test vectors.
        assert_eq!(fnv1a64(b""), 0xcbf29ce484222325);
        assert_eq!(fnv1a64(b"a"), 0xaf63dc4c8601ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x85944171f73967e8);
    }

    #[test]
    fn features_of_a_short_word() {
        let h = HashedConfig::default().init().unwrap();
        // "<ab>" has length 4: whole token, the two 3-grams; 4-gram == whole token is skipped.
        assert_eq!(h.features("Ab"), vec!["<ab>", "<ab", "ab>"]);
        assert_eq!(h.features(""), vec!["<>"]);
        assert_eq!(h.features("  ,;"), vec!["<>"]);
    }

    /// With 2^20 buckets these texts' features do not collide, so the cosine of the embeddings
    /// must equal the one of the brute-force feature-count vectors (computed on strings).
    #[test]
    fn cosine_matches_brute_force_feature_counts() {
        let h = HashedConfig {
            dim: 1 << 20,
            ..HashedConfig::default()
        }
        .init()
        .unwrap();
        let count = |t: &str| {
            let mut m: HashMap<String, f64> = HashMap::new();
            for f in h.features(t) {
                *m.entry(f).or_default() += 1.0;
            }
            m
        };
        let pairs = [
            ("kitchen sink", "the sink"),
            ("couch", "the couch"),
            ("sofa", "couch"),
            ("banana", "bandana"),
        ];
        for (a, b) in pairs {
            let (ca, cb) = (count(a), count(b));
            let dot: f64 = ca.iter().map(|(k, v)| v * cb.get(k).unwrap_or(&0.0)).sum();
            let na: f64 = ca.values().map(|v| v * v).sum::<f64>().sqrt();
            let nb: f64 = cb.values().map(|v| v * v).sum::<f64>().sqrt();
            let expected = dot / (na * nb);
            let v = h.embed_batch(&[a, b]).unwrap();
            let got = cosine_similarity(&v[0], &v[1]);
            assert!(
                (f64::from(got) - expected).abs() < 1e-6,
                "{a} / {b}: {got} vs {expected}"
            );
        }
        assert!(
            HashedConfig {
                dim: 0,
                ..Default::default()
            }
            .init()
            .is_err()
        );
        assert!(
            HashedConfig {
                min_n: 4,
                max_n: 3,
                ..Default::default()
            }
            .init()
            .is_err()
        );
    }

    #[test]
    fn vectors_are_unit_and_deterministic() {
        let h = HashedConfig::default().init().unwrap();
        let texts = ["fridge", "", "naïve café über", "kitchen sink"];
        let a = h.embed_batch(&texts).unwrap();
        let b = h.embed_batch(&texts).unwrap();
        assert_eq!(a, b);
        for v in &a {
            assert_eq!(v.len(), 384);
            let n: f32 = v.iter().map(|x| x * x).sum::<f32>().sqrt();
            assert!((n - 1.0).abs() < 1e-6);
        }
        // Exact count vector for a text without collisions at dim 384 is checked by hand:
        // "" has the single feature "<>", so the vector is a one-hot.
        let e = &a[1];
        let hot = (fnv1a64(b"<>") % 384) as usize;
        assert_eq!(e[hot], 1.0);
        assert_eq!(e.iter().filter(|&&x| x != 0.0).count(), 1);
    }
}
