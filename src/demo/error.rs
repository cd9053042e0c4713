//! [`DemoError`]: what stops the demo as a whole (a failing stage does not: it is recorded in
//! the report and the stages after it report what they can).

use std::path::PathBuf;

/// Why the demo could not start or could not write its report.
#[derive(Debug, thiserror::Error)]
pub enum DemoError {
    /// A file or folder could not be read, written or renamed.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A JSON file could not be read or written.
    #[error("{path}: {message}")]
    Json {
        /// The file.
        path: PathBuf,
        /// What was wrong.
        message: String,
    },
    /// A config field has an invalid value.
    #[error("demo config field `{field}`: {message}")]
    InvalidConfig {
        /// The field, e.g. `queries`.
        field: &'static str,
        /// What was expected.
        message: String,
    },
    /// The scene loaded but holds no object.
    #[error("{path}: the scene has no objects")]
    EmptyScene {
        /// The scene file.
        path: PathBuf,
    },
    /// No cache folder could be chosen (no `$HOME`, no `--cache`).
    #[error("no cache folder: set $HOME or $XDG_CACHE_HOME, or pass --cache DIR")]
    NoCacheDir,
}

impl DemoError {
    /// An [`DemoError::Io`] for `path`.
    pub fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.into();
        move |source| Self::Io { path, source }
    }
}

impl From<crate::store::StoreError> for DemoError {
    fn from(e: crate::store::StoreError) -> Self {
        Self::Io {
            path: e.path,
            source: e.source,
        }
    }
}
