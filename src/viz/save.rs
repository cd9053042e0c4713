//! [`save_png`]: an image written to a file atomically, with an error naming it.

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

/// Writes `img` to `path` as a PNG, atomically ([`crate::store::write_file`]: a reader never
/// sees half a picture).
///
/// # Errors
/// [`VizError`] naming the file.
pub fn save_png(img: &image::RgbImage, path: &Path) -> Result<(), VizError> {
    let error = |source| VizError {
        path: path.to_path_buf(),
        source,
    };
    let mut bytes = std::io::Cursor::new(Vec::new());
    img.write_to(&mut bytes, image::ImageFormat::Png)
        .map_err(error)?;
    crate::store::write_file(path, bytes.get_ref()).map_err(|e| VizError {
        path: e.path,
        source: image::ImageError::IoError(e.source),
    })
}
