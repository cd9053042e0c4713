//! [`GoalEncoder`]: turns goal text into the goal embedding of the observation.
//!
//! A local trait until `usanet::embed::Embedder` lands on main; [`HashedGoalEncoder`] is the
//! deterministic default (feature hashing of lower-cased words and word bigrams, L2-normalised).

/// Encodes goal text into a fixed-size float vector.
pub trait GoalEncoder: Send + Sync {
    /// The embedding dimension.
    fn dim(&self) -> usize;
    /// The embedding of `text`, `dim()` values.
    fn encode(&self, text: &str) -> Vec<f32>;
}

/// Feature hashing of words and word bigrams into `dim` buckets (signed), L2-normalised.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct HashedGoalEncoder {
    dim: usize,
}

impl HashedGoalEncoder {
    /// The default dimension, 384 (that of all-MiniLM-L6-v2, so spaces do not change when the
    /// learned encoder replaces it).
    pub const DEFAULT_DIM: usize = 384;

    /// An encoder of dimension `dim` (at least 1).
    pub fn new(dim: usize) -> Self {
        Self { dim: dim.max(1) }
    }
}

impl Default for HashedGoalEncoder {
    fn default() -> Self {
        Self::new(Self::DEFAULT_DIM)
    }
}

fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

impl GoalEncoder for HashedGoalEncoder {
    fn dim(&self) -> usize {
        self.dim
    }

    fn encode(&self, text: &str) -> Vec<f32> {
        let lower = text.to_lowercase();
        let words: Vec<&str> = lower
            .split(|c: char| !c.is_alphanumeric())
            .filter(|w| !w.is_empty())
            .collect();
        let mut v = vec![0.0f32; self.dim];
        let mut add = |feature: &str| {
            let h = fnv1a64(feature.as_bytes());
            let i = (h % self.dim as u64) as usize;
            v[i] += if (h >> 63) == 0 { 1.0 } else { -1.0 };
        };
        for w in &words {
            add(w);
        }
        for pair in words.windows(2) {
            add(&format!("{} {}", pair[0], pair[1]));
        }
        let norm = v.iter().map(|x| x * x).sum::<f32>().sqrt();
        if norm > 0.0 {
            v.iter_mut().for_each(|x| *x /= norm);
        }
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_norm_and_deterministic() {
        let e = HashedGoalEncoder::default();
        let a = e.encode("go to the sofa");
        assert_eq!(a.len(), 384);
        assert!((a.iter().map(|x| x * x).sum::<f32>() - 1.0).abs() < 1e-5);
        assert_eq!(a, e.encode("Go to the SOFA"));
        assert_ne!(a, e.encode("go to the bed"));
    }
}
