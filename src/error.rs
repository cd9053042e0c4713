//! The crate-wide error type.

use crate::agent::AgentError;
use crate::demo::DemoError;
use crate::embed::EmbedError;
use crate::env::EnvError;
use crate::eval::EvalError;
use crate::import::ImportError;
use crate::language::LanguageError;
use crate::map::MapError;
use crate::physics::PhysicsError;
use crate::plan::PlanError;
use crate::scene::SceneError;
use crate::scene::generate::GenerateError;
use crate::sensor::SensorError;
use crate::store::StoreError;
use crate::viz::VizError;

/// Any usanet error; each module's error converts into it.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A scene could not be loaded, generated or written.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// A scene could not be generated.
    #[error(transparent)]
    Generate(#[from] GenerateError),
    /// The physics world could not be built or queried.
    #[error(transparent)]
    Physics(#[from] PhysicsError),
    /// A sensor (camera, renderer, noise, bias model) operation failed.
    #[error(transparent)]
    Sensor(#[from] SensorError),
    /// An environment could not be built, reset or stepped.
    #[error(transparent)]
    Env(#[from] EnvError),
    /// A plan could not be made.
    #[error(transparent)]
    Plan(#[from] PlanError),
    /// A text encoder could not be loaded, fetched or run.
    #[error(transparent)]
    Embed(#[from] EmbedError),
    /// A goal text could not be resolved, or a lexicon read.
    #[error(transparent)]
    Language(#[from] LanguageError),
    /// A USA-Net map could not be trained, saved, loaded or evaluated.
    #[error(transparent)]
    Map(#[from] MapError),
    /// A scan could not be imported or exported.
    #[error(transparent)]
    Import(#[from] ImportError),
    /// A planner evaluation could not be run or written.
    #[error(transparent)]
    Eval(#[from] EvalError),
    /// The online map or the mapping agent failed.
    #[error(transparent)]
    Agent(#[from] AgentError),
    /// The demo could not start or write its report.
    #[error(transparent)]
    Demo(#[from] DemoError),
    /// A file or folder could not be written or published atomically.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// A picture could not be written.
    #[error(transparent)]
    Viz(#[from] VizError),
}

/// `Result` with the crate [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
