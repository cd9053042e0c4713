//! Errors of the importers.

use std::path::PathBuf;

use crate::sensor::{DatasetError, SensorError};

/// Why a scan could not be imported or exported.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A file or one of its fields does not have the documented form.
    #[error("{path}: {field}: {message}")]
    Field {
        /// The file (for a file inside an archive: `archive.r3d/rgbd/0.depth`).
        path: PathBuf,
        /// The field, line or entry (`metadata.K`, `line 12`, `depth`).
        field: String,
        /// What was found and what was expected.
        message: String,
    },
    /// The scan holds no frame that could be imported.
    #[error("{path}: no frame to import ({message})")]
    Empty {
        /// The input.
        path: PathBuf,
        /// Why every frame was left out.
        message: String,
    },
    /// The output dataset could not be written.
    #[error(transparent)]
    Dataset(#[from] DatasetError),
    /// Intrinsics or another camera parameter is invalid.
    #[error(transparent)]
    Sensor(#[from] SensorError),
}

impl ImportError {
    /// An [`ImportError::Field`] for `path` and `field`.
    pub fn field(
        path: impl Into<PathBuf>,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        Self::Field {
            path: path.into(),
            field: field.into(),
            message: message.into(),
        }
    }

    /// An [`ImportError::Io`] for `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }
}

impl From<crate::store::StoreError> for ImportError {
    fn from(e: crate::store::StoreError) -> Self {
        Self::Io {
            path: e.path,
            source: e.source,
        }
    }
}
