//! The navigation environment: text-goal ObjectNav-style episodes in a scene.
//!
//! Entry points: [`EnvSpec`] (declarative config, `envs/*.toml`), [`NavEnv`] (`reset` /
//! `step`), [`VecEnv`] (N envs stepped in parallel, auto-reset, batched buffers), [`Action`],
//! [`SpaceSpec`] (observation and action spaces, pose bounds, action scaling),
//! [`expert_action`] (follows a grid plan), [`rollout`] (success, SPL, collision rate of a
//! policy; [`rollout_episodes`] on a fixed [`EpisodeSet`]), [`spl`] / [`soft_spl`] (Habitat-Lab's measures, in every [`StepInfo`]).
//!
//! Planner access: [`NavEnv::plan`] with any planner; [`NavEnv::expert_plan`] with the
//! expert's [`ExpertPlanner`], a grid over the exact [`crate::plan::GroundTruthField`] or over
//! the USA-Net map of the scene ([`ExpertSpec`], maps cached by [`cached_map`]).

mod action;
mod classes;
mod context;
mod demonstrations;
mod embedded_data;
mod encoder;
mod episode_generation;
mod episodes;
mod error;
mod expert;
mod expert_planner;
mod goal;
mod goal_check;
mod house_episodes;
mod house_split;
mod houses;
mod map_expert;
mod metrics;
mod motion;
mod nav_env;
mod observation;
mod rollout;
mod spaces;
mod spec;
mod vec_env;

pub use self::action::{Action, ActionMode, DiscreteAction};
pub use self::classes::ClassTable;
pub use self::context::SceneContext;
pub use self::demonstrations::{
    DEMONSTRATIONS_FORMAT, Demonstration, DemonstrationSet, GymAction, expert_or_stop,
    record_demonstrations, replay_demonstration,
};
pub use self::embedded_data::install_embedded_data;
pub use self::encoder::{default_encoder, encoder_for, encoder_from_name, encoder_warning};
pub use self::episodes::{
    AgentState, DEFAULT_DATASET, EpisodeInfo, EpisodeSet, IN_MEMORY_SCENE, Instruction, NavEpisode,
    ObjectGoal, ObjectViewLocation, habitat_from_usanet, habitat_rotation_from_yaw,
    usanet_from_habitat, yaw_from_habitat_rotation,
};
pub use self::error::EnvError;
pub use self::expert::{expert_action, expert_action_checked};
pub use self::expert_planner::ExpertPlanner;
pub use self::goal::{EpisodeChoice, GoalClass, ResetOptions};
pub use self::house_episodes::{
    DIFFICULTIES, HouseEpisodesConfig, SYNONYM_TEMPLATES, house_episode_sets,
};
pub use self::house_split::{
    GoalSplit, HOUSES_DATASET, HouseId, HouseSplit, HousesSpec, MAX_FIXED_SPLIT, TEST_SEED_BASE,
    TRAIN_SEEDS, UNSEEN_ONE_IN, VAL_SEED_BASE, goal_split_of,
};
pub use self::houses::HouseCache;
pub use self::map_expert::{ExpertSource, ExpertSpec, MapCacheEntry, cached_map};
pub use self::metrics::{soft_spl, spl};
pub use self::motion::{CollisionMode, MotionConfig, MotionOutcome};
pub use self::nav_env::{NavEnv, SCENE_CACHE_SIZE, StepResult};
pub use self::observation::{Observation, StepInfo};
pub use self::rollout::{
    EpisodeRow, RolloutPolicy, RolloutReport, random_action, rollout, rollout_env, rollout_episodes,
};
pub use self::spaces::{
    ActionScale, ActionSpace, ActionValue, Dtype, ObservationSpace, POSE_LIMIT_M, SpaceSpec,
};
pub use self::spec::{DATA_DIR_VAR, ENVS_DIR_VAR, EnvSpec, RewardConfig, SensorSpec, TaskSpec};
pub use self::vec_env::{AutoresetMode, FinalStep, VecEnv, VecStep};
pub use crate::scene::STRUCTURAL_LABELS;
