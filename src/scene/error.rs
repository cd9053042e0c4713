//! Errors of scene loading and generation.

use std::path::PathBuf;

/// An error while reading, parsing or writing a scene. Every variant names the file and, where
/// it applies, the field at fault.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A glTF/GLB file is malformed.
    #[error("{path}: invalid glTF: {message}")]
    Gltf {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A JSON file is malformed or does not match the expected schema.
    #[error("{path}: invalid JSON: {message}")]
    Json {
        /// The file.
        path: PathBuf,
        /// What is wrong, including line and column when known.
        message: String,
    },
    /// A field holds a value that is not allowed (NaN, wrong length, negative scale, ...).
    #[error("{path}: field `{field}`: {message}")]
    InvalidField {
        /// The file.
        path: PathBuf,
        /// The field, as a dotted path (`object_instances[2].rotation`).
        field: String,
        /// What was expected.
        message: String,
    },
    /// A file, template or asset referenced by another file does not exist.
    #[error("{path}: {what} `{reference}` not found{hint}")]
    MissingReference {
        /// The file holding the reference.
        path: PathBuf,
        /// What kind of thing is referenced ("render asset", "object template", "scene").
        what: String,
        /// The reference as written.
        reference: String,
        /// Extra help, such as the names that do exist (starts with `"; "` or is empty).
        hint: String,
    },
    /// A mesh has no triangles or inconsistent attributes.
    #[error("{path}: mesh `{mesh}`: {message}")]
    InvalidMesh {
        /// The file.
        path: PathBuf,
        /// The mesh or node name.
        mesh: String,
        /// What is wrong.
        message: String,
    },
    /// The file kind is not one usanet reads.
    #[error(
        "{path}: unsupported scene file (expected .glb, .gltf, *.scene_instance.json or *.scene_dataset_config.json)"
    )]
    UnsupportedFormat {
        /// The file.
        path: PathBuf,
    },
    /// A URDF file is malformed.
    #[error("{path}: invalid URDF: {message}")]
    Urdf {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

impl SceneError {
    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }

    /// An invalid field of `path`.
    pub fn field(
        path: impl Into<PathBuf>,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        Self::InvalidField {
            path: path.into(),
            field: field.into(),
            message: message.into(),
        }
    }
}
