//! [`MapError`]: why a map could not be configured, trained, saved, loaded or evaluated.

use std::path::PathBuf;

/// Errors of the map module.
#[derive(Debug, thiserror::Error)]
pub enum MapError {
    /// A config field holds an unusable value.
    #[error("map config field `{field}`: {message}")]
    InvalidConfig {
        /// The field.
        field: &'static str,
        /// What was expected and what was found.
        message: String,
    },
    /// The training data cannot be used.
    #[error("training data: {message}")]
    Data {
        /// What is wrong.
        message: String,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A JSON file could not be parsed or written.
    #[error("{path}: {message}")]
    Json {
        /// The file.
        path: PathBuf,
        /// The parser's message.
        message: String,
    },
    /// A burn record (weights or optimizer state) could not be saved or loaded.
    #[error("{path}: burn record: {message}")]
    Record {
        /// The file.
        path: PathBuf,
        /// burn's message.
        message: String,
    },
    /// A tensor could not be read back.
    #[error("tensor readback: {message}")]
    Readback {
        /// burn's message.
        message: String,
    },
    /// The text encoder failed.
    #[error(transparent)]
    Embed(#[from] crate::embed::EmbedError),
    /// A sensor operation failed.
    #[error(transparent)]
    Sensor(#[from] crate::sensor::SensorError),
    /// A captured dataset could not be read.
    #[error(transparent)]
    Dataset(#[from] crate::sensor::DatasetError),
    /// A scene operation failed.
    #[error(transparent)]
    Scene(#[from] crate::scene::SceneError),
    /// The scan trajectory could not be planned.
    #[error(transparent)]
    Trajectory(#[from] crate::sensor::TrajectoryError),
    /// The simulated capture failed.
    #[error(transparent)]
    Capture(#[from] crate::sensor::CaptureError),
    /// The physics world could not be built.
    #[error(transparent)]
    Physics(#[from] crate::physics::PhysicsError),
}

impl MapError {
    pub(crate) fn config(field: &'static str, message: impl Into<String>) -> Self {
        Self::InvalidConfig {
            field,
            message: message.into(),
        }
    }
}

impl From<crate::store::StoreError> for MapError {
    fn from(e: crate::store::StoreError) -> Self {
        Self::Io {
            path: e.path,
            source: e.source,
        }
    }
}
