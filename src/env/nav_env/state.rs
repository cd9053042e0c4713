//! The [`NavEnv`] type: its state, constructors and accessors.

use std::path::PathBuf;
use std::sync::Arc;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::embed::Embedder;
use crate::env::context::SceneContext;
use crate::env::encoder::encoder_for;
use crate::env::episodes::{EpisodeSet, IN_MEMORY_SCENE};
use crate::env::error::{EnvError, Result};
use crate::env::goal::GoalClass;
use crate::env::house_split::HouseId;
use crate::env::houses::{HouseCache, HouseDraw};
use crate::env::observation::{Observation, StepInfo};
use crate::env::spec::EnvSpec;
use crate::eval::QuerySpec;
use crate::math::Vec2;
use crate::physics::RobotPose;
use crate::sensor::{Camera, Intrinsics, NoiseModel};

/// A loaded scene: (path, dataset scene name) and its context.
pub(super) type CachedScene = ((Option<PathBuf>, Option<String>), Arc<SceneContext>);

/// The result of [`NavEnv::step`].
#[derive(Clone, Debug, PartialEq)]
pub struct StepResult {
    /// The new observation.
    pub observation: Observation,
    /// The step's reward (see [`crate::env::RewardConfig`]).
    pub reward: f32,
    /// The episode ended by a stop action.
    pub terminated: bool,
    /// The episode hit `max_episode_steps`.
    pub truncated: bool,
    /// Information (goal text, geodesic distance, collisions, success).
    pub info: StepInfo,
}

/// The running episode.
pub(super) struct Episode {
    pub(super) goal: GoalClass,
    pub(super) goal_text: String,
    pub(super) embedding: Vec<f32>,
    pub(super) pose: RobotPose,
    pub(super) noise: NoiseModel,
    /// Whether the noise model changes anything (not the `none` preset).
    pub(super) noise_active: bool,
    pub(super) info: StepInfo,
    pub(super) done: bool,
    /// Stop actions in a row so far (spec field `task.stop_hold_steps`).
    pub(super) stop_streak: u32,
}

/// A text-goal navigation environment (ObjectNav with language goals).
///
/// Each episode picks a goal (text, label, or a class of the scene sampled uniformly and
/// phrased through the spec's templates) and a uniformly random free start from which the
/// goal is reachable; `step` moves the robot with rapier's character controller and renders
/// the head camera. Deterministic: the same seed gives bit-identical episodes.
pub struct NavEnv {
    pub(super) spec: EnvSpec,
    pub(super) ctx: Arc<SceneContext>,
    pub(super) encoder: Arc<dyn Embedder>,
    pub(super) intrinsics: Intrinsics,
    pub(super) rng: ChaCha8Rng,
    pub(super) episode: Option<Episode>,
    /// Recently used scenes, most recent last.
    pub(super) scenes: Vec<CachedScene>,
    /// Whether a frame's tile rows are rendered in parallel (else on the calling thread).
    pub(super) parallel_render: bool,
    /// The episode set (spec field `task.episodes_file`), once read.
    pub(super) episodes: Option<Arc<EpisodeSet>>,
    /// The set's episode the next walking reset replays.
    pub(super) next_episode: usize,
    /// The phrasings sampled goal texts are drawn from (spec field `task.phrasings`; empty:
    /// the templates).
    pub(super) phrasings: Vec<QuerySpec>,
    /// The house draws of a `[scene.houses]` spec ([`crate::env::HousesSpec`]).
    pub(super) houses: Option<HouseDraw>,
}

impl std::fmt::Debug for NavEnv {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NavEnv")
            .field("id", &self.spec.id)
            .field("ctx", &self.ctx)
            .finish()
    }
}

impl NavEnv {
    /// Loads the spec's scene (and episode set, if any) and builds an env with the spec's
    /// encoder ([`crate::env::encoder_for`]).
    ///
    /// # Errors
    /// Spec, scene and physics errors; [`EnvError::NoUsableGoal`] when no object of the scene
    /// can be an episode's goal (only structure, or the whole room as one object).
    pub fn new(spec: EnvSpec) -> Result<Self> {
        spec.validate()?;
        let encoder = encoder_for(&spec.id, &spec.encoder)?;
        let (houses, ctx) = match spec.scene.houses {
            Some(_) => {
                let (draw, id, ctx) = crate::env::houses::first_house(&spec)?;
                (Some((draw, id)), ctx)
            }
            None => (None, SceneContext::from_spec(&spec)?),
        };
        crate::env::goal_check::check_usable_goals(&ctx, &spec)?;
        let mut env = Self::with_context(spec, ctx, encoder);
        if let Some((draw, id)) = houses {
            env.houses = Some(draw);
            env.switch_house(id)?;
        }
        env.episode_set()?;
        Ok(env)
    }

    /// An env over a shared scene context and encoder (the spec must be the one the context
    /// was built from).
    pub fn with_context(spec: EnvSpec, ctx: Arc<SceneContext>, encoder: Arc<dyn Embedder>) -> Self {
        let intrinsics = Intrinsics::d435(spec.sensor.width, spec.sensor.height);
        let rng = ChaCha8Rng::seed_from_u64(spec.seed);
        // Built-in files, parsed by `EnvSpec::validate` and guarded by a test.
        let phrasings = spec
            .task
            .phrasings
            .and_then(|p| p.queries().ok())
            .unwrap_or_default();
        Self {
            houses: HouseDraw::of_spec(&spec),
            phrasings,
            spec,
            ctx,
            encoder,
            intrinsics,
            rng,
            episode: None,
            scenes: Vec::new(),
            parallel_render: true,
            episodes: None,
            next_episode: 0,
        }
    }

    /// The spec.
    pub fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    /// The generated house the env is in (`None` in a scene file).
    pub fn house(&self) -> Option<HouseId> {
        let path = self.spec.scene.path.as_deref()?;
        HouseId::of_scene(path, self.spec.scene.name.as_deref())
    }

    /// The cache of built houses of a `[scene.houses]` env (`None` otherwise).
    pub fn house_cache(&self) -> Option<&Arc<HouseCache>> {
        self.houses.as_ref().map(HouseDraw::cache)
    }

    /// Makes `cache` the env's cache of built houses (a [`crate::env::VecEnv`]'s envs share one);
    /// nothing for an env without `[scene.houses]`.
    pub fn set_house_cache(&mut self, cache: Arc<HouseCache>) {
        if let Some(h) = self.houses.as_mut() {
            h.set_cache(cache);
        }
    }

    /// The `scene_id` of infos: the house's name, else the dataset scene's name or the scene
    /// file's path.
    pub(super) fn scene_id(&self) -> String {
        match (&self.spec.scene.path, &self.spec.scene.name) {
            (_, Some(n)) => n.clone(),
            (Some(p), None) => p.display().to_string(),
            (None, None) => IN_MEMORY_SCENE.to_string(),
        }
    }

    /// The shared scene context.
    pub fn context(&self) -> &Arc<SceneContext> {
        &self.ctx
    }

    /// Whether [`NavEnv::step`] renders a frame's tile rows in parallel (the default) or on the
    /// calling thread (a [`crate::env::VecEnv`] hands whole frames to its threads instead). The
    /// frames are the same either way, bit for bit.
    pub fn set_parallel_render(&mut self, parallel: bool) {
        self.parallel_render = parallel;
    }

    /// The head camera at the robot's true pose (`None` before the first reset): what the next
    /// observation renders.
    pub fn camera(&self) -> Option<Camera> {
        let e = self.episode.as_ref()?;
        Some(self.camera_at(e.pose))
    }

    fn camera_at(&self, pose: RobotPose) -> Camera {
        Camera::stretch_head(
            self.intrinsics,
            pose.x,
            pose.y,
            self.ctx.floor_z(),
            pose.yaw,
            self.spec.sensor.pitch_deg.to_radians(),
        )
    }

    /// The goal embedding dimension.
    pub fn embedding_dim(&self) -> usize {
        self.encoder.dim()
    }

    /// The robot's pose (`None` before the first reset).
    pub fn pose(&self) -> Option<RobotPose> {
        self.episode.as_ref().map(|e| e.pose)
    }

    /// The current goal class (`None` before the first reset).
    pub fn goal(&self) -> Option<&GoalClass> {
        self.episode.as_ref().map(|e| &e.goal)
    }

    /// The latest info (`None` before the first reset).
    pub fn info(&self) -> Option<&StepInfo> {
        self.episode.as_ref().map(|e| &e.info)
    }

    /// Places the robot at `pose` (tests, scripted starts) and recomputes the distances.
    ///
    /// # Errors
    /// [`EnvError::NeedsReset`] before the first reset.
    pub fn set_pose(&mut self, pose: RobotPose) -> Result<(), EnvError> {
        let ctx = self.ctx.clone();
        let e = self
            .episode
            .as_mut()
            .ok_or(EnvError::NeedsReset("before reset"))?;
        e.pose = pose;
        e.info.true_pose = [pose.x, pose.y, pose.yaw];
        let p = Vec2::new(pose.x, pose.y);
        e.info.geodesic_distance_m = ctx.geodesic_m(&e.goal.field, p);
        e.info.distance_to_goal_m = ctx.distance_to_goal(p, &e.goal);
        Ok(())
    }

    /// The goal text of the episode (`None` before the first reset).
    pub fn goal_text(&self) -> Option<&str> {
        self.episode.as_ref().map(|e| e.goal_text.as_str())
    }
}
