//! [`NavEnv`]: one text-goal navigation environment, one concept per file.
//!
//! - `state`: the env's fields, constructors and accessors ([`NavEnv::new`],
//!   [`NavEnv::with_context`]) and [`StepResult`];
//! - `episode_draw`: [`NavEnv::reset`], [`NavEnv::sample_episode`], the goal and free start of
//!   a fresh episode;
//! - `episode_replay`: the episode set ([`NavEnv::episode_set`]) and a replayed episode's
//!   scene, goal and start;
//! - `scene_switch`: [`NavEnv::switch_scene_with`], the scene cache ([`SCENE_CACHE_SIZE`]) and
//!   generated houses;
//! - `stepping`: [`NavEnv::check_action`], [`NavEnv::step`] and the observation;
//! - `expert_action`: [`NavEnv::goal_point`], [`NavEnv::plan`], [`NavEnv::expert_plan`],
//!   [`NavEnv::expert_action`].

mod episode_draw;
mod episode_replay;
mod expert_action;
mod scene_switch;
mod state;
mod stepping;

pub use self::scene_switch::SCENE_CACHE_SIZE;
pub use self::state::{NavEnv, StepResult};
