//! [`LanguageError`]: why a lexicon could not be read or a goal text could not be resolved.

use crate::embed::EmbedError;

/// Errors of the language module.
#[derive(Debug, thiserror::Error)]
pub enum LanguageError {
    /// A lexicon line is malformed.
    #[error("{source_name}:{line}: {message}")]
    Lexicon {
        /// The file (or built-in text) it came from.
        source_name: String,
        /// Its line number, from 1.
        line: usize,
        /// What was expected.
        message: String,
    },
    /// The text encoder failed.
    #[error("goal text encoder: {0}")]
    Encoder(#[from] EmbedError),
    /// A resolver config holds an unusable value.
    #[error("{0}")]
    Config(String),
    /// A resolver was built with no candidate to resolve to.
    #[error("no goal candidates: the scene has no object labels a goal can name")]
    NoCandidates,
    /// A goal text is empty.
    #[error("goal text is empty; expected words naming an object, a use or a room")]
    EmptyGoal,
    /// Nothing in the scene matches the goal text well enough.
    #[error(
        "goal `{goal}` matches nothing in the scene well enough (best score {best:.3}, needs \
         {threshold:.3}); nearest candidates: {nearest}"
    )]
    NoMatch {
        /// The goal text.
        goal: String,
        /// The best candidate's score.
        best: f32,
        /// The score a match needs ([`super::GoalResolver::threshold`]).
        threshold: f32,
        /// The nearest candidates with their scores, best first (`sofa 0.41, bed 0.38`).
        nearest: String,
    },
}
