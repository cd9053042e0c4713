//! The goal text encoder: any [`crate::embed::Embedder`]; [`default_encoder`] is the
//! deterministic hashed encoder (384-d, the dimension of MiniLM, so the two swap without
//! changing observation spaces).

use std::sync::Arc;

use crate::Result;
use crate::embed::{Embedder, HashedConfig};

/// The default goal encoder: [`crate::embed::Hashed`] with its default config (384-d). Pass a
/// [`crate::embed::MiniLm`] to [`super::NavEnv::with_context`] for learned embeddings.
///
/// # Errors
/// The encoder's config errors.
pub fn default_encoder() -> Result<Arc<dyn Embedder>> {
    Ok(Arc::new(HashedConfig::default().init()?))
}
