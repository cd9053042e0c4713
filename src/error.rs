//! The crate-wide error type.

use crate::embed::EmbedError;
use crate::scene::SceneError;

/// Any usanet error; each module's error converts into it.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A scene could not be loaded, generated or written.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// A text encoder could not be loaded, fetched or run.
    #[error(transparent)]
    Embed(#[from] EmbedError),
}

/// `Result` with the crate [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
