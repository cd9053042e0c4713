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
    /// A planner could not be built (a plan that fails is counted, not an error).
    #[error(transparent)]
    Plan(#[from] PlanError),
    /// The physics world of the true scene failed.
    #[error(transparent)]
    Physics(#[from] PhysicsError),
    /// A file could not be written.
    #[error("writing {path}: {message}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The cause.
        message: String,
    },
}

impl EvalError {
    pub(crate) fn write(path: &std::path::Path, e: impl std::fmt::Display) -> Self {
        Self::Write {
            path: path.to_path_buf(),
            message: e.to_string(),
        }
    }
}
