//! Errors of the sensor module.

use std::path::PathBuf;

/// Why a sensor operation (camera set-up, rendering, noise config, bias model) failed.
#[derive(Debug, thiserror::Error)]
pub enum SensorError {
    /// A camera, noise or bias parameter is out of its valid range.
    #[error("invalid {field}: {value} ({expected})")]
    InvalidParameter {
        /// The parameter, such as `"intrinsics.fx"` or `"noise.depth_sigma0_m"`.
        field: &'static str,
        /// The offending value, formatted.
        value: String,
        /// What was expected, such as `"a finite value > 0"`.
        expected: &'static str,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A JSON file (poses, noise config) did not have the expected shape.
    #[error("{path}: {message}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What was wrong, naming the field.
        message: String,
    },
    /// An image could not be encoded or written.
    #[error("{path}: {source}")]
    Image {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: image::ImageError,
    },
}

impl SensorError {
    /// An [`SensorError::InvalidParameter`] for `field` holding `value`.
    pub fn invalid(
        field: &'static str,
        value: impl std::fmt::Display,
        expected: &'static str,
    ) -> Self {
        Self::InvalidParameter {
            field,
            value: value.to_string(),
            expected,
        }
    }
}
