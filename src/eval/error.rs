//! Errors of the evaluation harness.

use std::path::PathBuf;

use crate::physics::PhysicsError;
use crate::plan::PlanError;

/// Why an evaluation could not be run or written.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// A config field is out of range.
    #[error("harness config `{field}`: {message}")]
    Config {
        /// The field.
        field: &'static str,
        /// What was expected.
        message: String,
    },
    /// The scene offers nothing to evaluate on.
    #[error("scene `{scene}`: {message}")]
    Scene {
        /// The scene's name.
        scene: String,
        /// What is missing.
        message: String,
    },
    /// A goal text could not be resolved (nothing matched, the encoder failed).
    #[error("goal resolution: {0}")]
    Goal(#[from] crate::language::LanguageError),
    /// A planner could not be built (a plan that fails is counted, not an error).
    #[error(transparent)]
    Plan(#[from] PlanError),
    /// The physics world of the true scene failed.
    #[error(transparent)]
    Physics(#[from] PhysicsError),
    /// A queries file is unreadable or malformed, or names labels the scene lacks.
    #[error("{}: {message}", location(path, *line))]
    Queries {
        /// The file.
        path: PathBuf,
        /// The line, from 1 (0: the file as a whole).
        line: usize,
        /// What was expected.
        message: String,
    },
    /// A file could not be written.
    #[error("writing {path}: {message}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The cause.
        message: String,
    },
}

/// `path line N`, or `path` for line 0.
fn location(path: &std::path::Path, line: usize) -> String {
    if line == 0 {
        path.display().to_string()
    } else {
        format!("{} line {line}", path.display())
    }
}

impl EvalError {
    pub(crate) fn write(path: &std::path::Path, e: impl std::fmt::Display) -> Self {
        Self::Write {
            path: path.to_path_buf(),
            message: e.to_string(),
        }
    }
}

impl From<crate::viz::VizError> for EvalError {
    fn from(e: crate::viz::VizError) -> Self {
        Self::write(&e.path, e.source)
    }
}
