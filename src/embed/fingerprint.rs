//! [`fingerprint`]: what identifies an encoder (its weights and tokenizer, or its hashing
//! settings) in artefact keys: a sha256 of its embeddings of fixed probe texts.

use sha2::{Digest, Sha256};

use super::{EmbedError, Embedder};

/// Texts whose embeddings identify an encoder.
const PROBE_TEXTS: [&str; 2] = ["usanet demo cache probe", "go to the fridge"];

/// The hex sha256 of `encoder`'s dimension and its embeddings of two probe texts: equal for
/// encoders that embed alike, different when weights, tokenizer or settings differ.
///
/// # Errors
/// The encoder's error on the probe texts.
pub fn fingerprint(encoder: &dyn Embedder) -> Result<String, EmbedError> {
    let vectors = encoder.embed_batch(&PROBE_TEXTS)?;
    let mut h = Sha256::new();
    h.update((encoder.dim() as u64).to_le_bytes());
    for v in vectors {
        for x in v {
            h.update(x.to_bits().to_le_bytes());
        }
    }
    Ok(crate::store::hex(&h.finalize()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::embed::HashedConfig;

    #[test]
    fn fingerprint_tells_encoders_apart() {
        let a = fingerprint(&HashedConfig::default().init().unwrap()).unwrap();
        assert_eq!(
            a,
            fingerprint(&HashedConfig::default().init().unwrap()).unwrap()
        );
        assert_eq!(a.len(), 64);
        let other = HashedConfig {
            max_n: 4,
            ..HashedConfig::default()
        }
        .init()
        .unwrap();
        assert_ne!(a, fingerprint(&other).unwrap());
    }
}
