//! The goal text encoder: any [`crate::embed::Embedder`], chosen in the env spec's `[encoder]`
//! table (`type = "hashed"` or `type = "minilm"`, an [`EncoderConfig`]). [`default_encoder`] is
//! the deterministic hashed encoder (384-d, the dimension of MiniLM, so the two swap without
//! changing observation spaces).

use std::sync::Arc;

use crate::Result;
use crate::embed::{Embedder, EncoderConfig, HashedConfig};

use super::error::EnvError;

/// The default goal encoder: [`crate::embed::Hashed`] with its default config (384-d).
///
/// # Errors
/// The encoder's config errors.
pub fn default_encoder() -> Result<Arc<dyn Embedder>> {
    Ok(Arc::new(HashedConfig::default().init()?))
}

/// The spec's encoder: the default hashed encoder config, or MiniLM from its model folder
/// (`~/.cache/usanet/models/all-MiniLM-L6-v2`, `$USANET_MODEL_DIR` or `model_dir`), behind an
/// embedding cache. An env never downloads the model: a missing file is
/// [`EnvError::EncoderModelMissing`], which says to run `usanet models fetch`.
///
/// # Errors
/// [`EnvError::EncoderModelMissing`]; the encoder's loading errors.
pub fn encoder_for(id: &str, config: &EncoderConfig) -> Result<Arc<dyn Embedder>> {
    if let EncoderConfig::MiniLm(c) = config {
        let files = c.model_files()?;
        if let Some(path) = files.first_missing() {
            return Err(EnvError::EncoderModelMissing {
                id: id.into(),
                path,
            }
            .into());
        }
    }
    Ok(Arc::new(config.init_cached()?))
}
