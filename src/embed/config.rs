//! [`EncoderConfig`]: which text encoder to use, as a serde enum tagged by `type`.

use serde::{Deserialize, Serialize};

use super::{
    CachedEmbedder, EmbedError, Embedder, HashedConfig, MiniLmConfig, ModelFiles, ModelPackage,
    ModelSource, MpnetConfig, SplitZipSource,
};

/// Choice of text encoder (`{"type": "minilm", ...}`, `{"type": "mpnet", ...}` or
/// `{"type": "hashed", ...}`).
///
/// The default is MiniLM. There is no automatic fallback: if the MiniLM files cannot be found
/// or fetched, [`init`](Self::init) fails; the hashed encoder is used only when configured.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "type", deny_unknown_fields)]
pub enum EncoderConfig {
    /// The all-MiniLM-L6-v2 sentence encoder (needs its model files).
    #[serde(rename = "minilm")]
    MiniLm(MiniLmConfig),
    /// The all-mpnet-base-v2 sentence encoder (needs its model files, about 420 MB).
    #[serde(rename = "mpnet")]
    Mpnet(MpnetConfig),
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
            Self::Mpnet(c) => Box::new(c.init()?),
            Self::Hashed(c) => Box::new(c.init()?),
        })
    }

    /// The `type` tag: `minilm`, `mpnet` or `hashed`.
    pub fn kind(&self) -> &'static str {
        match self {
            Self::MiniLm(_) => "minilm",
            Self::Mpnet(_) => "mpnet",
            Self::Hashed(_) => "hashed",
        }
    }

    /// The model folder of an encoder with weights (`None` for the hashed encoder).
    pub fn model_files(&self) -> Result<Option<ModelFiles>, EmbedError> {
        Ok(match self {
            Self::MiniLm(c) => Some(c.model_files()?),
            Self::Mpnet(c) => Some(c.model_files()?),
            Self::Hashed(_) => None,
        })
    }

    /// Where the model files come from (`None` for the hashed encoder).
    pub fn package(&self) -> Option<Box<dyn ModelPackage>> {
        match self {
            Self::MiniLm(_) => Some(Box::new(ModelSource::default())),
            Self::Mpnet(_) => Some(Box::new(SplitZipSource::all_mpnet_base_v2())),
            Self::Hashed(_) => None,
        }
    }

    /// Whether missing model files may be fetched (`false` for the hashed encoder).
    pub fn fetch_if_missing(&self) -> bool {
        match self {
            Self::MiniLm(c) => c.fetch_if_missing,
            Self::Mpnet(c) => c.fetch_if_missing,
            Self::Hashed(_) => false,
        }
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
        let c: EncoderConfig =
            serde_json::from_str(r#"{"type": "mpnet", "max_batch": 8}"#).unwrap();
        assert_eq!(c.kind(), "mpnet");
        assert!(matches!(
            c,
            EncoderConfig::Mpnet(MpnetConfig { max_batch: 8, .. })
        ));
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
