//! [`AgentError`]: why an online map or the mapping agent could not be built or stepped.

use crate::env::EnvError;
use crate::map::MapError;

/// Errors of the agent module.
#[derive(Debug, thiserror::Error)]
pub enum AgentError {
    /// A config field holds an unusable value.
    #[error("mapping config field `{field}`: {message}")]
    InvalidConfig {
        /// The field (dotted path inside [`super::MappingAgentConfig`]).
        field: &'static str,
        /// What was expected and what was found.
        message: String,
    },
    /// An observation does not fit the env it came from.
    #[error("observation: {0}")]
    Observation(String),
    /// The map could not be trained or queried.
    #[error(transparent)]
    Map(#[from] MapError),
    /// A picture could not be written.
    #[error(transparent)]
    Viz(#[from] crate::viz::VizError),
    /// The env failed (reset, step, goal resolution).
    #[error(transparent)]
    Env(#[from] EnvError),
}

impl AgentError {
    /// An [`AgentError::InvalidConfig`].
    pub(crate) fn config(field: &'static str, message: impl Into<String>) -> Self {
        Self::InvalidConfig {
            field,
            message: message.into(),
        }
    }
}
