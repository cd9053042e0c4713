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
    /// A scene could not be loaded or generated.
    #[error(transparent)]
    Scene(#[from] crate::scene::SceneError),
    /// The apartment could not be generated.
    #[error(transparent)]
    Generate(#[from] crate::scene::generate::GenerateError),
    /// The physics world could not be built.
    #[error(transparent)]
    Physics(#[from] crate::physics::PhysicsError),
    /// The capture or the bias curve failed.
    #[error(transparent)]
    Sensor(#[from] crate::sensor::SensorError),
    /// The text encoder could not be loaded.
    #[error(transparent)]
    Embed(#[from] crate::embed::EmbedError),
    /// A query could not be resolved.
    #[error(transparent)]
    Language(#[from] crate::language::LanguageError),
    /// The map could not be trained, loaded or measured.
    #[error(transparent)]
    Map(#[from] crate::map::MapError),
    /// A path could not be planned.
    #[error(transparent)]
    Plan(#[from] crate::plan::PlanError),
    /// The planner evaluation failed.
    #[error(transparent)]
    Eval(#[from] crate::eval::EvalError),
    /// The rollout's env failed.
    #[error(transparent)]
    Env(#[from] crate::env::EnvError),
    /// A picture could not be drawn.
    #[error(transparent)]
    Viz(#[from] crate::viz::VizError),
}

/// `Result` with [`DemoError`], what the demo's stages return.
pub type Result<T, E = DemoError> = std::result::Result<T, E>;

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
