//! [`EncoderConfig`]: which text encoder to use, as a serde enum tagged by `type`.

use serde::{Deserialize, Serialize};

use super::{CachedEmbedder, EmbedError, Embedder, HashedConfig, MiniLmConfig};

/// Choice of text encoder (`{"type": "minilm", ...}` or `{"type": "hashed", ...}`).
///
/// The default is MiniLM. There is no automatic fallback: if the MiniLM files cannot be found
/// or fetched, [`init`](Self::init) fails; the hashed encoder is used only when configured.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "type", deny_unknown_fields)]
pub enum EncoderConfig {
    /// The all-MiniLM-L6-v2 sentence encoder (needs its model files).
    #[serde(rename = "minilm")]
    MiniLm(MiniLmConfig),
    /// The weight-free character n-gram encoder (spelling only; tests and explicit fallback).
    #[serde(rename = "hashed")]
    Hashed(HashedConfig),
}

impl Default for EncoderConfig {
    fn default() -> Self {
        Self::MiniLm(MiniLmConfig::default())
    }
}

impl EncoderConfig {
    /// Builds the configured encoder.
    pub fn init(&self) -> Result<Box<dyn Embedder>, EmbedError> {
        Ok(match self {
            Self::MiniLm(c) => Box::new(c.init()?),
            Self::Hashed(c) => Box::new(c.init()?),
        })
    }

    /// Builds the configured encoder behind a [`CachedEmbedder`].
    pub fn init_cached(&self) -> Result<CachedEmbedder<Box<dyn Embedder>>, EmbedError> {
        Ok(CachedEmbedder::new(self.init()?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tagged_by_type() {
        let c: EncoderConfig = serde_json::from_str(r#"{"type": "hashed", "dim": 64}"#).unwrap();
        assert_eq!(
            c,
            EncoderConfig::Hashed(HashedConfig {
                dim: 64,
                ..HashedConfig::default()
            })
        );
        let c: EncoderConfig = serde_json::from_str(r#"{"type": "minilm"}"#).unwrap();
        assert_eq!(c, EncoderConfig::default());
        assert!(serde_json::from_str::<EncoderConfig>(r#"{"type": "clip"}"#).is_err());
        assert!(serde_json::from_str::<EncoderConfig>(r#"{"dim": 64}"#).is_err());
        let round = serde_json::to_string(&EncoderConfig::default()).unwrap();
        assert!(round.contains(r#""type":"minilm""#), "{round}");
    }

    #[test]
    fn missing_model_is_an_error_not_a_fallback() {
        let dir = tempfile::tempdir().unwrap();
        let c = EncoderConfig::MiniLm(MiniLmConfig {
            model_dir: Some(dir.path().join("absent")),
            fetch_if_missing: false,
            ..MiniLmConfig::default()
        });
        match c.init() {
            Err(EmbedError::ModelFileMissing { path }) => {
                assert!(path.ends_with("model.safetensors"), "{path:?}")
            }
            Err(e) => panic!("expected ModelFileMissing, got {e}"),
            Ok(_) => panic!("expected an error, got an encoder"),
        }
    }
}
