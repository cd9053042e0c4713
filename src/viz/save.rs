//! [`save_png`]: an image written to a file, with an error naming it.

use std::path::{Path, PathBuf};

/// An image could not be encoded or written.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {source}")]
pub struct VizError {
    /// The file.
    pub path: PathBuf,
    /// The encoder's or the file system's error.
    #[source]
    pub source: image::ImageError,
}

/// Writes `img` to `path` (the format from the extension: PNG for `.png`).
///
/// # Errors
/// [`VizError`] naming the file.
pub fn save_png(img: &image::RgbImage, path: &Path) -> Result<(), VizError> {
    img.save(path).map_err(|source| VizError {
        path: path.to_path_buf(),
        source,
    })
}
