//! Errors of the scene generator.

use crate::scene::SceneError;

/// An error while generating or writing a scene.
#[derive(Debug, thiserror::Error)]
pub enum GenerateError {
    /// A [`GeneratorConfig`](super::GeneratorConfig) field is out of range.
    #[error("generator config: field `{field}`: {message}")]
    Config {
        /// The field name.
        field: String,
        /// What was expected.
        message: String,
    },
    /// No valid layout was found (should not happen with the built-in presets).
    #[error("preset `{preset}`, seed {seed}: no valid layout after {attempts} attempts")]
    Layout {
        /// The preset name.
        preset: String,
        /// The seed.
        seed: u64,
        /// How many layouts were tried.
        attempts: usize,
    },
    /// Writing the dataset failed.
    #[error(transparent)]
    Write(#[from] SceneError),
}
