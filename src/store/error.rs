//! [`StoreError`]: an I/O error and the path it happened at.

use std::path::{Path, PathBuf};

/// A file or folder could not be created, written, synced or renamed.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {source}")]
pub struct StoreError {
    /// The file or folder.
    pub path: PathBuf,
    /// The underlying error.
    #[source]
    pub source: std::io::Error,
}

impl StoreError {
    /// A [`StoreError`] at `path`.
    pub fn new(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        Self {
            path: path.as_ref().to_path_buf(),
            source,
        }
    }

    /// A closure turning an [`std::io::Error`] into a [`StoreError`] at `path`.
    pub(crate) fn at(path: &Path) -> impl FnOnce(std::io::Error) -> Self + '_ {
        move |source| Self::new(path, source)
    }
}
