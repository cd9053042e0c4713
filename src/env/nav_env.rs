//! [`NavEnv`]: one text-goal navigation environment.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use rand::{Rng, RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::error::Result;
use crate::embed::Embedder;
use crate::grid::Cell;
use crate::math::Affine3A;
use crate::math::{Vec2, Vec3};
use crate::physics::{RobotPose, wrap_angle};
use crate::plan::{Goal, PlannedPath, Planner};
use crate::sensor::{Camera, Intrinsics, NoiseConfig, NoiseModel};

use super::action::Action;
use super::context::SceneContext;
use super::encoder::encoder_for;
use super::episodes::{
    DEFAULT_DATASET, EpisodeInfo, EpisodeSet, IN_MEMORY_SCENE, Instruction, NavEpisode, ObjectGoal,
    habitat_from_usanet, habitat_rotation_from_yaw, view_points,
};
use super::error::EnvError;
use super::goal::{EpisodeChoice, GoalClass, ResetOptions};
use super::house_split::{HOUSES_DATASET, HouseId};
use super::houses::{HouseCache, HouseDraw};
use super::metrics::{soft_spl, spl};
use super::motion::apply_motion;
use super::observation::{Observation, StepInfo};
use super::spec::EnvSpec;
use crate::eval::QuerySpec;

/// Tries to find a free start pose.
const START_TRIES: usize = 1000;

/// Scenes an env keeps loaded after a [`ResetOptions::scene`] switch (least recently used
/// dropped first).
pub const SCENE_CACHE_SIZE: usize = 4;

/// A loaded scene: (path, dataset scene name) and its context.
type CachedScene = ((Option<PathBuf>, Option<String>), Arc<SceneContext>);

/// The result of [`NavEnv::step`].
#[derive(Clone, Debug, PartialEq)]
pub struct StepResult {
    /// The new observation.
    pub observation: Observation,
    /// The step's reward (see [`super::RewardConfig`]).
    pub reward: f32,
    /// The episode ended by a stop action.
    pub terminated: bool,
    /// The episode hit `max_episode_steps`.
    pub truncated: bool,
    /// Information (goal text, geodesic distance, collisions, success).
    pub info: StepInfo,
}

struct Episode {
    goal: GoalClass,
    goal_text: String,
    embedding: Vec<f32>,
    pose: RobotPose,
    noise: NoiseModel,
    /// Whether the noise model changes anything (not the `none` preset).
    noise_active: bool,
    info: StepInfo,
    done: bool,
    /// Stop actions in a row so far (spec field `task.stop_hold_steps`).
    stop_streak: u32,
}

/// A text-goal navigation environment (ObjectNav with language goals).
///
/// Each episode picks a goal (text, label, or a class of the scene sampled uniformly and
/// phrased through the spec's templates) and a uniformly random free start from which the
/// goal is reachable; `step` moves the robot with rapier's character controller and renders
/// the head camera. Deterministic: the same seed gives bit-identical episodes.
pub struct NavEnv {
    spec: EnvSpec,
    ctx: Arc<SceneContext>,
    encoder: Arc<dyn Embedder>,
    intrinsics: Intrinsics,
    rng: ChaCha8Rng,
    episode: Option<Episode>,
    /// Recently used scenes, most recent last.
    scenes: Vec<CachedScene>,
    /// Whether a frame's tile rows are rendered in parallel (else on the calling thread).
    parallel_render: bool,
    /// The episode set (spec field `task.episodes_file`), once read.
    episodes: Option<Arc<EpisodeSet>>,
    /// The set's episode the next walking reset replays.
    next_episode: usize,
    /// The phrasings sampled goal texts are drawn from (spec field `task.phrasings`; empty:
    /// the templates).
    phrasings: Vec<QuerySpec>,
    /// The house draws of a `[scene.houses]` spec ([`super::HousesSpec`]).
    houses: Option<HouseDraw>,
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
    /// encoder ([`super::encoder_for`]).
    ///
    /// # Errors
    /// Spec, scene and physics errors; [`EnvError::NoUsableGoal`] when no object of the scene
    /// can be an episode's goal (only structure, or the whole room as one object).
    pub fn new(spec: EnvSpec) -> Result<Self> {
        spec.validate()?;
        let encoder = encoder_for(&spec.id, &spec.encoder)?;
        let (houses, ctx) = match spec.scene.houses {
            Some(_) => {
                let (draw, id, ctx) = super::houses::first_house(&spec)?;
                (Some((draw, id)), ctx)
            }
            None => (None, SceneContext::from_spec(&spec)?),
        };
        super::goal_check::check_usable_goals(&ctx, &spec)?;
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

    /// Makes `cache` the env's cache of built houses (a [`super::VecEnv`]'s envs share one);
    /// nothing for an env without `[scene.houses]`.
    pub fn set_house_cache(&mut self, cache: Arc<HouseCache>) {
        if let Some(h) = self.houses.as_mut() {
            h.set_cache(cache);
        }
    }

    /// The `scene_id` of infos: the house's name, else the dataset scene's name or the scene
    /// file's path.
    fn scene_id(&self) -> String {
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
    /// calling thread (a [`super::VecEnv`] hands whole frames to its threads instead). The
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

    /// Starts an episode. `seed` re-seeds the env's generator (same seed, same episode);
    /// `None` continues from it.
    ///
    /// With [`ResetOptions::episode`], or when the spec names an episode set
    /// (`task.episodes_file`) and the options name no scene, goal or label, the episode is
    /// replayed from the set: its scene (switched to unless current), start pose, goal class
    /// (`object_category`) and goal text. Successive resets walk the set in order; a reset
    /// with a seed `s` goes to episode `s mod len`. The seed still seeds the sensor noise.
    ///
    /// # Errors
    /// [`EnvError::UnknownGoal`] for a goal naming no object, [`EnvError::NoStart`];
    /// [`EnvError::EpisodesIo`], [`EnvError::EpisodeFormat`], [`EnvError::NoSuchEpisode`]
    /// for episode sets.
    pub fn reset(
        &mut self,
        seed: Option<u64>,
        options: &ResetOptions,
    ) -> Result<(Observation, StepInfo)> {
        if let Some(s) = seed {
            self.rng = ChaCha8Rng::seed_from_u64(s);
        }
        let (goal, goal_text, pose) = match self.episode_to_replay(seed, options)? {
            Some(ep) => self.replay_setup(&ep)?,
            None => {
                match &options.scene {
                    Some(path) => self.switch_scene(path.clone(), options.scene_name.clone())?,
                    None => self.draw_house(seed)?,
                }
                self.draw_episode(options)?
            }
        };
        self.start_episode(goal, goal_text, pose)
    }

    /// Draws a fresh episode as `reset(Some(seed), &ResetOptions::default())` does in an env
    /// without an episode set (same goal, text and start pose), without rendering: a
    /// [`NavEpisode`] of the current scene whose `goals` hold the goal objects with their
    /// view points. The env's episode is unchanged, its generator re-seeded.
    ///
    /// # Errors
    /// As [`NavEnv::reset`].
    pub fn sample_episode(&mut self, seed: u64) -> Result<NavEpisode> {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        let (goal, goal_text, pose) = self.draw_episode(&ResetOptions::default())?;
        let ctx = self.ctx.clone();
        // Scene paths canonical where they exist (as a written and read set holds them).
        let canonical = |p: &PathBuf| {
            p.canonicalize()
                .unwrap_or_else(|_| p.clone())
                .to_string_lossy()
                .into_owned()
        };
        let (scene_id, scene_dataset_config) = match (&self.spec.scene.path, &self.spec.scene.name)
        {
            _ if self.house().is_some() => (self.scene_id(), HOUSES_DATASET.to_string()),
            (None, _) => (IN_MEMORY_SCENE.to_string(), DEFAULT_DATASET.to_string()),
            (Some(p), None) => (canonical(p), DEFAULT_DATASET.into()),
            (Some(p), Some(n)) => (n.clone(), canonical(p)),
        };
        let floor_z = ctx.floor_z();
        Ok(NavEpisode {
            episode_id: seed.to_string(),
            scene_id,
            scene_dataset_config,
            start_position: habitat_from_usanet(Vec3::new(pose.x, pose.y, floor_z)),
            start_rotation: habitat_rotation_from_yaw(pose.yaw),
            info: EpisodeInfo {
                geodesic_distance: ctx.geodesic_m(&goal.field, Vec2::new(pose.x, pose.y)),
                seed: Some(seed),
                ..EpisodeInfo::default()
            },
            object_category: goal.label.clone(),
            instruction: Some(Instruction {
                instruction_text: goal_text,
            }),
            goals: self.goals_of(&goal),
        })
    }

    /// The goal objects of `class` in Habitat's form: bounds centre and view points (the
    /// centres of the free cells within the success distance of each object, facing it).
    pub fn goals_of(&self, class: &GoalClass) -> Vec<ObjectGoal> {
        let ctx = &self.ctx;
        let grid = ctx.grid();
        class
            .instance_ids
            .iter()
            .filter_map(|&id| {
                let o = ctx.scene().object_by_id(id)?;
                let (lo, hi) = o.bounds()?;
                let centre = 0.5 * (lo + hi);
                let cells = ctx.object_region(id).iter().map(|&c| grid.cell_center(c));
                Some(ObjectGoal {
                    position: habitat_from_usanet(centre),
                    radius: None,
                    object_id: id,
                    object_name: o.name.clone(),
                    object_category: o.label.clone(),
                    view_points: view_points(cells, ctx.floor_z(), centre),
                })
            })
            .collect()
    }

    /// The env's episode set (spec field `task.episodes_file`), read on first use; `None`
    /// when the spec names none.
    ///
    /// # Errors
    /// [`EnvError::EpisodesIo`] / [`EnvError::EpisodeFormat`] naming the file.
    pub fn episode_set(&mut self) -> Result<Option<Arc<EpisodeSet>>, EnvError> {
        if self.episodes.is_none()
            && let Some(path) = &self.spec.task.episodes_file
        {
            self.episodes = Some(Arc::new(EpisodeSet::read(path)?));
        }
        Ok(self.episodes.clone())
    }

    /// Makes `set` the env's episode set (instead of the spec's file), walked from its first
    /// episode.
    pub fn set_episode_set(&mut self, set: Arc<EpisodeSet>) {
        self.episodes = Some(set);
        self.next_episode = 0;
    }

    /// The episode a reset replays, if any (see [`NavEnv::reset`]).
    fn episode_to_replay(
        &mut self,
        seed: Option<u64>,
        options: &ResetOptions,
    ) -> Result<Option<NavEpisode>, EnvError> {
        match &options.episode {
            Some(EpisodeChoice::Episode(ep)) => {
                ep.validate(Path::new("<reset options>"), "episode")?;
                Ok(Some((**ep).clone()))
            }
            Some(EpisodeChoice::Index(i)) => {
                let set = self.episode_set()?;
                let count = set.as_ref().map_or(0, |s| s.len());
                let ep = set
                    .and_then(|s| s.episodes.get(*i).cloned())
                    .ok_or(EnvError::NoSuchEpisode { index: *i, count })?;
                self.next_episode = i + 1;
                Ok(Some(ep))
            }
            None if options.scene.is_none()
                && options.goal.is_none()
                && options.goal_label.is_none() =>
            {
                let Some(set) = self.episode_set()? else {
                    return Ok(None);
                };
                if set.is_empty() {
                    return Err(EnvError::NoSuchEpisode { index: 0, count: 0 });
                }
                let n = set.len();
                let i = match seed {
                    Some(s) => (s % n as u64) as usize,
                    None => self.next_episode % n,
                };
                self.next_episode = i + 1;
                Ok(Some(set.episodes[i].clone()))
            }
            None => Ok(None),
        }
    }

    /// Switches to `ep`'s scene unless it is the current one; its goal class, text and start.
    /// Where the scene file `path` of an episode is: `path` itself when it exists, else below
    /// the spec's [`super::spec::SceneSpec::scenes_dir`] (the path, then its file name).
    ///
    /// # Errors
    /// [`EnvError::EpisodeSceneMissing`] naming every place tried.
    fn locate_episode_scene(&self, path: &Path) -> Result<PathBuf> {
        let mut tried = vec![path.to_path_buf()];
        if let Some(root) = &self.spec.scene.scenes_dir {
            let below: PathBuf = path
                .components()
                .filter(|c| matches!(c, std::path::Component::Normal(_)))
                .collect();
            tried.push(root.join(below));
            if let Some(file) = path.file_name() {
                tried.push(root.join(file));
            }
        }
        tried.dedup();
        match tried.iter().find(|p| p.is_file()) {
            Some(found) => Ok(found.clone()),
            None => Err(EnvError::EpisodeSceneMissing {
                scene: path.to_path_buf(),
                tried: tried
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", "),
            }),
        }
    }

    fn replay_setup(&mut self, ep: &NavEpisode) -> Result<(GoalClass, String, RobotPose)> {
        if ep.scene_id != IN_MEMORY_SCENE {
            let (path, name) = ep.scene();
            let held = self.spec.scene.name.as_deref();
            let current = self.spec.scene.path.as_deref().is_some_and(|p| {
                (p == path
                    || matches!((p.canonicalize(), path.canonicalize()), (Ok(a), Ok(b)) if a == b))
                    && self.spec.scene.name == name
                    // By id: the held scene, whichever folder the episode file names it in.
                    || ep.names_scene(p, held)
            });
            if !current {
                match HouseId::of_scene(&path, name.as_deref()) {
                    Some(id) => self.switch_house(id)?,
                    None => {
                        let path = self.locate_episode_scene(&path)?;
                        self.switch_scene(path, name)?;
                    }
                }
            }
        }
        let ctx = self.ctx.clone();
        let goal = match ctx.classes().iter().find(|c| c.label == ep.object_category) {
            Some(c) => c.clone(),
            None => {
                let text = ep.goal_text().unwrap_or(&ep.object_category);
                match ctx.class_for_text(text, &self.encoder) {
                    Ok(c) if c.label == ep.object_category => c,
                    _ => {
                        return Err(EnvError::UnknownGoal {
                            goal: ep.object_category.clone(),
                            labels: ctx.labels().join(", "),
                        });
                    }
                }
            }
        };
        let text = match ep.goal_text() {
            Some(t) => t.to_string(),
            None => goal.sample_phrasing(&self.phrasings, &self.spec.task.templates, &mut self.rng),
        };
        Ok((goal, text, ep.start_pose()))
    }

    /// The goal class, goal text and start pose of a fresh episode (options' goal, label or
    /// the spec's goal, else a class drawn uniformly; a start drawn uniformly).
    fn draw_episode(&mut self, options: &ResetOptions) -> Result<(GoalClass, String, RobotPose)> {
        let ctx = self.ctx.clone();
        let (goal, goal_text) = if let Some(text) =
            options.goal.as_ref().or(self.spec.task.goal.as_ref())
        {
            (ctx.class_for_text(text, &self.encoder)?, text.clone())
        } else {
            let class = if let Some(label) = &options.goal_label {
                ctx.classes()
                    .iter()
                    .find(|c| &c.label == label)
                    .cloned()
                    .ok_or_else(|| EnvError::UnknownGoal {
                        goal: label.clone(),
                        labels: ctx.labels().join(", "),
                    })?
            } else {
                let classes = ctx.classes();
                if classes.is_empty() {
                    return Err(EnvError::UnknownGoal {
                        goal: "<sampled>".into(),
                        labels: String::new(),
                    });
                }
                classes[self.rng.random_range(0..classes.len())].clone()
            };
            let text =
                class.sample_phrasing(&self.phrasings, &self.spec.task.templates, &mut self.rng);
            (class, text)
        };
        let pose = self.sample_start(&goal)?;
        Ok((goal, goal_text, pose))
    }

    /// Starts the episode (noise drawn from the generator) and observes.
    fn start_episode(
        &mut self,
        goal: GoalClass,
        goal_text: String,
        pose: RobotPose,
    ) -> Result<(Observation, StepInfo)> {
        let ctx = self.ctx.clone();
        let noise_config = NoiseConfig::preset(&self.spec.sensor.noise)?;
        let noise_active = noise_config != NoiseConfig::none();
        let noise = NoiseModel::new(noise_config.with_seed(self.rng.next_u64()))?;
        let embedding = self.encoder.embed(&goal_text)?;
        let p = Vec2::new(pose.x, pose.y);
        let geodesic = ctx.geodesic_m(&goal.field, p);
        let info = StepInfo {
            goal_text: goal_text.clone(),
            goal_label: goal.label.clone(),
            geodesic_distance_m: geodesic,
            start_geodesic_m: geodesic.unwrap_or(0.0),
            distance_to_goal_m: ctx.distance_to_goal(p, &goal),
            scene_id: self.scene_id(),
            split: self
                .house()
                .map(|h| h.split.name().to_string())
                .unwrap_or_default(),
            ..StepInfo::default()
        };
        self.episode = Some(Episode {
            goal,
            goal_text,
            embedding,
            pose,
            noise,
            noise_active,
            info,
            done: false,
            stop_streak: 0,
        });
        let obs = self.observe()?;
        let info = self
            .episode
            .as_ref()
            .map(|e| e.info.clone())
            .unwrap_or_default();
        Ok((obs, info))
    }

    /// Makes `path` (dataset scene `name`) the env's scene, loading it unless it is the current
    /// one or cached.
    fn switch_scene(&mut self, path: PathBuf, name: Option<String>) -> Result<()> {
        match HouseId::of_scene(&path, name.as_deref()) {
            Some(id) => self.switch_house(id),
            None => self.switch_scene_with(path, name, None),
        }
    }

    /// Makes house `id` the env's scene: from the house cache of a `[scene.houses]` env
    /// (built into it unless there), else through the env's own scene cache.
    fn switch_house(&mut self, id: HouseId) -> Result<()> {
        if self.house() == Some(id) {
            return Ok(());
        }
        let Some(draw) = &self.houses else {
            return self.switch_scene_with(HOUSES_DATASET.into(), Some(id.name()), None);
        };
        let ctx = draw.cache().get_or_build(id, &self.spec)?;
        self.ctx = ctx;
        self.spec = self
            .spec
            .clone()
            .with_scene(HOUSES_DATASET, Some(id.name()));
        self.episode = None;
        Ok(())
    }

    /// The house of the reset about to start ([`super::HousesSpec::switch_every_episodes`];
    /// a reset with `seed` draws from it alone), switched to; nothing without
    /// `[scene.houses]`.
    fn draw_house(&mut self, seed: Option<u64>) -> Result<()> {
        let Some(draw) = self.houses.as_mut() else {
            return Ok(());
        };
        let id = draw.next(seed)?;
        self.switch_house(id)
    }

    /// As a [`ResetOptions::scene`] switch, with an already built context of that scene (a
    /// [`super::VecEnv`] loads a scene once for all its envs). The next call must be a reset.
    ///
    /// # Errors
    /// Scene loading errors when `ctx` is `None` and the scene is neither current nor cached.
    pub fn switch_scene_with(
        &mut self,
        path: PathBuf,
        name: Option<String>,
        ctx: Option<Arc<SceneContext>>,
    ) -> Result<()> {
        let key = (Some(path.clone()), name.clone());
        let current = (self.spec.scene.path.clone(), self.spec.scene.name.clone());
        if key == current {
            return Ok(());
        }
        let cached = self.scenes.iter().position(|(k, _)| *k == key);
        let ctx = match (ctx, cached) {
            (Some(c), i) => {
                if let Some(i) = i {
                    self.scenes.remove(i);
                }
                c
            }
            (None, Some(i)) => self.scenes.remove(i).1,
            (None, None) => {
                SceneContext::from_spec(&self.spec.clone().with_scene(path.clone(), name.clone()))?
            }
        };
        let old = std::mem::replace(&mut self.ctx, ctx);
        self.scenes.push((current, old));
        if self.scenes.len() > SCENE_CACHE_SIZE {
            self.scenes.remove(0);
        }
        self.spec = self.spec.clone().with_scene(path, name);
        self.episode = None;
        Ok(())
    }

    fn sample_start(&mut self, goal: &GoalClass) -> Result<RobotPose, EnvError> {
        let grid = self.ctx.grid();
        let candidates: Vec<Cell> = (0..grid.data.len())
            .filter(|&i| {
                !grid.data[i] && goal.field.data[i].is_finite() && goal.field.data[i] > 0.0
            })
            .map(|i| grid.cell_of_index(i))
            .collect();
        if candidates.is_empty() {
            return Err(EnvError::Unreachable {
                label: goal.label.clone(),
                from: None,
            });
        }
        let success = self.spec.task.success_distance_m;
        for _ in 0..START_TRIES {
            let c = candidates[self.rng.random_range(0..candidates.len())];
            let centre = grid.cell_center(c);
            let half = 0.5 * grid.cell_m;
            let x = centre.x + self.rng.random_range(-half..half);
            let y = centre.y + self.rng.random_range(-half..half);
            let yaw = self
                .rng
                .random_range(-std::f32::consts::PI..std::f32::consts::PI);
            let pose = RobotPose::new(x, y, yaw);
            let free = self
                .ctx
                .physics()
                .contacts_at(pose)
                .map(|c| c.is_empty())
                .unwrap_or(false);
            if free
                && self.ctx.distance_to_goal(Vec2::new(x, y), goal) > goal.success_radius_m(success)
                && self.ctx.geodesic_m(&goal.field, Vec2::new(x, y)).is_some()
            {
                return Ok(pose);
            }
        }
        Err(EnvError::NoStart { tries: START_TRIES })
    }

    /// Checks `action` against the env's mode, velocity limits and (waypoints that are not a
    /// stop) the scene's floor bounds, without stepping.
    ///
    /// # Errors
    /// [`EnvError::InvalidAction`] naming the component and the allowed range.
    pub fn check_action(&self, action: &Action) -> Result<(), EnvError> {
        let m = self.spec.motion;
        action.validate(self.spec.action_mode, m.max_linear_mps, m.max_angular_radps)?;
        if let Action::Waypoint {
            x_m,
            y_m,
            stop: false,
        } = *action
        {
            let (lo, hi) = self.ctx.physics().bounds();
            if !(lo.x..=hi.x).contains(&x_m) || !(lo.y..=hi.y).contains(&y_m) {
                return Err(EnvError::InvalidAction(format!(
                    "waypoint ({x_m}, {y_m}): expected a point within the scene's bounds \
                     x in [{}, {}], y in [{}, {}]",
                    lo.x, hi.x, lo.y, hi.y
                )));
            }
        }
        Ok(())
    }

    /// Takes one action.
    ///
    /// # Errors
    /// [`EnvError::NeedsReset`] before a reset or after the episode ended;
    /// [`EnvError::InvalidAction`] for NaN, out-of-range or wrong-mode actions (the state is
    /// unchanged then).
    pub fn step(&mut self, action: &Action) -> Result<StepResult> {
        self.check_action(action)?;
        let m = self.spec.motion;
        let ctx = self.ctx.clone();
        let max_steps = self.spec.max_episode_steps;
        let r = self.spec.reward.clone();
        let success_m = self.spec.task.success_distance_m;
        let e = match self.episode.as_mut() {
            None => return Err(EnvError::NeedsReset("before reset")),
            Some(e) if e.done => {
                return Err(EnvError::NeedsReset("after the episode ended"));
            }
            Some(e) => e,
        };
        let mut reward = -r.time_penalty;
        let mut terminated = false;
        e.info.step_contacts = 0;
        let hold = self.spec.task.stop_hold_steps.max(1);
        let on_arrival = self.spec.task.success_on_arrival;
        if action.is_stop() {
            e.stop_streak += 1;
            // A stop short of `task.stop_hold_steps` in a row keeps the robot where it is.
            if e.stop_streak >= hold {
                terminated = true;
                e.info.success = e.info.distance_to_goal_m <= e.goal.success_radius_m(success_m);
                if e.info.success {
                    reward += r.success_bonus;
                }
            }
        } else {
            e.stop_streak = 0;
            let out = apply_motion(ctx.physics(), &m, e.pose, action);
            e.pose = out.pose;
            e.info.step_contacts = out.contacts;
            e.info.contacts += out.contacts;
            if out.contacts > 0 {
                e.info.collisions += 1;
                reward -= r.collision_penalty;
            }
            e.info.path_length_m += out.travelled_m;
            e.info.sim_time_s += out.duration_s;
            let p = Vec2::new(out.pose.x, out.pose.y);
            let before = e.info.geodesic_distance_m;
            let after = ctx.geodesic_m(&e.goal.field, p);
            if let (Some(b), Some(a)) = (before, after) {
                reward += r.progress_weight * (b - a);
            }
            if after.is_some() {
                e.info.geodesic_distance_m = after;
            }
            e.info.distance_to_goal_m = ctx.distance_to_goal(p, &e.goal);
            if on_arrival && e.info.distance_to_goal_m <= e.goal.success_radius_m(success_m) {
                terminated = true;
                e.info.success = true;
                reward += r.success_bonus;
            }
        }
        e.info.episode_step += 1;
        e.info.spl = spl(
            e.info.success,
            e.info.start_geodesic_m,
            e.info.path_length_m,
        );
        e.info.soft_spl = soft_spl(
            e.info.geodesic_distance_m,
            e.info.start_geodesic_m,
            e.info.path_length_m,
        );
        let truncated = !terminated && e.info.episode_step >= max_steps;
        e.done = terminated || truncated;
        let observation = self.observe()?;
        let info = self
            .episode
            .as_ref()
            .map(|e| e.info.clone())
            .unwrap_or_default();
        Ok(StepResult {
            observation,
            reward,
            terminated,
            truncated,
            info,
        })
    }

    fn observe(&mut self) -> Result<Observation, EnvError> {
        let camera = self.camera().ok_or(EnvError::NeedsReset("before reset"))?;
        let renderer = self.ctx.renderer();
        let mut frame = if self.parallel_render {
            renderer.render(&camera)
        } else {
            renderer.render_serial(&camera)
        };
        let s = &self.spec.sensor;
        let e = self
            .episode
            .as_mut()
            .ok_or(EnvError::NeedsReset("before reset"))?;
        // The `none` preset changes nothing: skip its per-pixel random draws.
        let reported = if e.noise_active {
            e.noise.apply(&mut frame, &camera.world_from_camera)
        } else {
            camera.world_from_camera
        };
        let reported_pose = reported_robot_pose(e.pose, &camera.world_from_camera, &reported);
        e.info.true_pose = [e.pose.x, e.pose.y, e.pose.yaw];
        e.info.reported_pose = reported_pose;
        let (lo, hi) = (s.min_depth_m, s.max_depth_m);
        let mut depth_m = frame.depth_m;
        for d in &mut depth_m {
            *d = if !d.is_finite() || *d < lo || *d <= 0.0 {
                0.0
            } else {
                d.min(hi)
            };
        }
        let class_id = s.class.then(|| {
            let table = self.ctx.class_table();
            frame
                .instance_id
                .iter()
                .map(|&i| table.class_of_instance(i))
                .collect()
        });
        let semantic = s.semantic.then_some(frame.instance_id);
        Ok(Observation {
            width: frame.width,
            height: frame.height,
            rgb: frame.rgb.into_flattened(),
            depth_m,
            pose: reported_pose,
            goal_embedding: e.embedding.clone(),
            semantic,
            class_id,
        })
    }

    /// The goal text of the episode (`None` before the first reset).
    pub fn goal_text(&self) -> Option<&str> {
        self.episode.as_ref().map(|e| e.goal_text.as_str())
    }

    /// The centre of the cell within 2 cells of `p` with the smallest geodesic distance to
    /// the goal plus offset.
    fn nearest_reachable_cell(&self, p: Vec2) -> Result<Vec2, EnvError> {
        let e = self
            .episode
            .as_ref()
            .ok_or(EnvError::NeedsReset("before reset"))?;
        self.ctx
            .nearest_geodesic_cell(&e.goal.field, p)
            .map(|(c, _)| self.ctx.grid().cell_center(c))
            .ok_or_else(|| EnvError::Unreachable {
                label: e.goal.label.clone(),
                from: Some([p.x, p.y]),
            })
    }

    /// The point of the goal region geodesically nearest to the robot (followed down the
    /// distance field).
    ///
    /// # Errors
    /// [`EnvError::NeedsReset`] before the first reset, [`EnvError::Unreachable`] when the
    /// robot has no reachable cell.
    pub fn goal_point(&self) -> Result<Vec2, EnvError> {
        let e = self
            .episode
            .as_ref()
            .ok_or(EnvError::NeedsReset("before reset"))?;
        let grid = self.ctx.grid();
        let field = &e.goal.field;
        let p = Vec2::new(e.pose.x, e.pose.y);
        let start = self.nearest_reachable_cell(p)?;
        let mut c = grid.cell_at(start).ok_or_else(|| EnvError::Unreachable {
            label: e.goal.label.clone(),
            from: Some([p.x, p.y]),
        })?;
        while field.data[grid.index(c)] > 0.0 {
            let here = field.data[grid.index(c)];
            let next = grid
                .neighbours8(c)
                .filter(|(n, _)| grid.can_step(c, *n))
                .map(|(n, _)| (n, field.data[grid.index(n)]))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            match next {
                Some((n, d)) if d < here => c = n,
                _ => break,
            }
        }
        Ok(grid.cell_center(c))
    }

    /// Plans from the robot to the nearest point of the goal region with `planner`.
    ///
    /// # Errors
    /// [`EnvError::NeedsReset`] before the first reset; the planner's errors.
    pub fn plan(&self, planner: &dyn Planner) -> Result<PlannedPath> {
        let pose = self.pose().ok_or(EnvError::NeedsReset("before reset"))?;
        let goal = self.goal_point()?;
        let p = Vec2::new(pose.x, pose.y);
        match planner.plan(p, &Goal::Point(goal)) {
            Ok(path) => Ok(path),
            // The robot stands on a cell the (conservative) grid calls occupied: plan from the
            // nearest cell that leads to the goal, and start the path at the robot.
            Err(crate::plan::PlanError::StartOccupied(_)) => {
                let start = self.nearest_reachable_cell(p)?;
                let mut path = planner.plan(start, &Goal::Point(goal))?;
                path.waypoints.insert(0, p);
                Ok(path)
            }
            Err(e) => Err(e.into()),
        }
    }

    /// Plans with the expert's planner (the spec's expert source, see
    /// [`SceneContext::expert_planner`]) from the robot to the goal region: on its grid, or,
    /// when that grid reaches no cell of the goal region, on its fallback grid (a map's grid
    /// without the clearance buffer). The path ends in the region cell chosen by
    /// [`Self::expert_goal_cell`] and goes on into the region as far as the expert's step grid
    /// is free.
    ///
    /// # Errors
    /// As [`NavEnv::plan`]; [`EnvError::ExpertNoPath`] when no grid has a free cell near the
    /// robot or reaches the goal region.
    pub fn expert_plan(&self) -> Result<PlannedPath> {
        let expert = self.ctx.expert_planner()?;
        let first = self.expert_plan_on(expert.primary(), "its grid");
        let mut path = match (first, expert.fallback()) {
            (Err(EnvError::Plan(_) | EnvError::ExpertNoPath { .. }), Some(fallback)) => {
                self.expert_plan_on(fallback, "its fallback grid without the buffer")
            }
            (r, _) => r,
        }?;
        extend_into_goal(expert.step_grid(), &mut path, GOAL_EXTENSION_M);
        Ok(path)
    }

    /// The expert's next action: stop once within the success distance of the goal, else
    /// follow [`Self::expert_plan`] ([`super::expert_action_checked`], discrete steps checked
    /// on the expert's step grid).
    ///
    /// # Errors
    /// As [`Self::expert_plan`]: [`EnvError::ExpertNoPath`] or a planner error when the expert
    /// gives up.
    pub fn expert_action(&self) -> Result<Action> {
        let info = self.info().ok_or(EnvError::NeedsReset("before reset"))?;
        let pose = self.pose().ok_or(EnvError::NeedsReset("before reset"))?;
        let mode = self.spec.action_mode;
        let motion = self.spec.motion;
        if info.distance_to_goal_m <= self.spec.task.success_distance_m {
            let none = PlannedPath {
                waypoints: Vec::new(),
                goal: Vec2::ZERO,
            };
            return Ok(super::expert_action(mode, &motion, pose, &none, true));
        }
        let path = self.expert_plan()?;
        let expert = self.ctx.expert_planner()?;
        let free = |a: Vec2, b: Vec2| expert.step_is_free(a, b);
        Ok(super::expert_action_checked(
            mode, &motion, pose, &path, false, &free,
        ))
    }

    /// A* with line-of-sight smoothing on `planner`'s grid (called `grid_name` in errors)
    /// from the robot to [`Self::expert_goal_cell`]. The robot may stand where the
    /// (conservative) grid is occupied: the path starts at the grid's nearest free cell (and
    /// then at the robot).
    fn expert_plan_on(
        &self,
        planner: &crate::plan::BaselinePlanner,
        grid_name: &str,
    ) -> Result<PlannedPath> {
        let grid = planner.grid();
        let pose = self.pose().ok_or(EnvError::NeedsReset("before reset"))?;
        let p = Vec2::new(pose.x, pose.y);
        let no_path = |what: String| EnvError::ExpertNoPath {
            grid: format!("{grid_name}, {}", self.expert_planner_name()),
            what,
        };
        let start = match crate::plan::free_cell(grid, p, true, 0.5) {
            Ok(c) if grid.cell_at(p) == Some(c) => p,
            Ok(c) => grid.cell_center(c),
            Err(_) => {
                return Err(no_path(format!(
                    "has no free cell within 0.5 m of the robot at ({:.2}, {:.2})",
                    p.x, p.y
                )));
            }
        };
        let target = self.expert_goal_cell(grid, start)?.ok_or_else(|| {
            no_path(format!(
                "reaches no cell of the goal region of `{}` from ({:.2}, {:.2})",
                self.goal().map_or("?", |g| g.label.as_str()),
                start.x,
                start.y
            ))
        })?;
        let mut path = planner.plan(start, &Goal::Point(target))?;
        if start != p {
            path.waypoints.insert(0, p);
        }
        Ok(path)
    }

    /// The centre of the cell of `grid` the expert aims for from `start`: among the goal
    /// region's cells that `grid` reaches, the one with the least path length plus
    /// [`SHALLOW_COST`] per metre its centre lies less than [`APPROACH_DEPTH_M`] inside the
    /// success distance (with discrete actions; else the nearest region cell). A cell on the
    /// region's edge leaves the robot, a few centimetres off its centre, just outside the
    /// success distance, and where the map's buffer closes the space in front of the object
    /// no free step leads further in: the expert then drove into the object (3 of 50 episodes
    /// on office_1). `None` when `grid` reaches no region cell.
    ///
    /// # Errors
    /// [`EnvError::NeedsReset`] before the first reset.
    fn expert_goal_cell(
        &self,
        grid: &crate::grid::OccupancyGrid,
        start: Vec2,
    ) -> Result<Option<Vec2>, EnvError> {
        let e = self
            .episode
            .as_ref()
            .ok_or(EnvError::NeedsReset("before reset"))?;
        let Some(from) = grid.cell_at(start) else {
            return Ok(None);
        };
        let env_grid = self.ctx.grid();
        let dist = crate::grid::distance_field(grid, &[from]);
        // Only fixed-length discrete steps can end on the region's edge with no free step
        // further in; waypoint and velocity actions stop where the path says.
        let depth_m = match self.spec.action_mode {
            super::action::ActionMode::Discrete => APPROACH_DEPTH_M,
            _ => 0.0,
        };
        let deep_m = self.spec.task.success_distance_m - depth_m;
        let mut best: Option<(Vec2, f32)> = None;
        for (&c, &object_m) in e.goal.region.iter().zip(&e.goal.region_distance_m) {
            let Some(k) = grid.cell_at(env_grid.cell_center(c)) else {
                continue;
            };
            let d = dist.data[grid.index(k)];
            let cost = d + SHALLOW_COST * (object_m - deep_m).max(0.0);
            if d.is_finite() && best.is_none_or(|b| cost < b.1) {
                best = Some((grid.cell_center(k), cost));
            }
        }
        Ok(best.map(|b| b.0))
    }

    /// The name of the expert's planner (for reports; does not build it).
    pub fn expert_planner_name(&self) -> String {
        self.ctx.expert_planner_name()
    }
}

/// How far inside the success distance the expert aims, metres (see
/// [`NavEnv::expert_goal_cell`]).
const APPROACH_DEPTH_M: f32 = 0.15;

/// Metres of path the expert gives for each metre its goal cell lies short of
/// [`APPROACH_DEPTH_M`] inside the success distance.
const SHALLOW_COST: f32 = 2.0;

/// How far the expert's path goes on past the goal region's nearest point, metres: success
/// is judged by the distance to the object from the robot's exact position, so the cell centre
/// the path ends at can leave the robot a few centimetres short, and a discrete step aimed at an
/// end closer than a step overshoots it in whatever direction the robot faces.
const GOAL_EXTENSION_M: f32 = 0.3;

/// Appends to `path` a point up to `length_m` further along its last segment, as far as that
/// extension crosses only free cells of `grid` (in thirds of `length_m`; none when no part
/// is free).
fn extend_into_goal(grid: &crate::grid::OccupancyGrid, path: &mut PlannedPath, length_m: f32) {
    let n = path.waypoints.len();
    if n < 2 {
        return;
    }
    let (a, b) = (path.waypoints[n - 2], path.waypoints[n - 1]);
    let d = b - a;
    let len = d.length();
    if len.is_nan() || len <= 1e-6 {
        return;
    }
    for k in (1..=3).rev() {
        let end = b + d * (length_m * k as f32 / 3.0 / len);
        if crate::grid::segment_is_free(grid, b, end) {
            path.waypoints.push(end);
            return;
        }
    }
}

/// The robot pose `[x, y, yaw]` that goes with the reported (noisy) camera pose: the true
/// pose moved by the camera's position error (x, y) and rotated by the yaw of its rotation
/// error (about world Z).
fn reported_robot_pose(truth: RobotPose, camera_true: &Affine3A, reported: &Affine3A) -> [f32; 3] {
    let dt = reported.translation - camera_true.translation;
    let dr = reported.matrix3 * camera_true.matrix3.transpose();
    let dyaw = dr.x_axis.y.atan2(dr.x_axis.x);
    [truth.x + dt.x, truth.y + dt.y, wrap_angle(truth.yaw + dyaw)]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Grid2;

    #[test]
    fn the_expert_path_goes_on_into_the_goal_as_far_as_the_grid_is_free() {
        // 0.1 m cells; column x = 1.2 m blocked.
        let mut g = Grid2::filled(Vec2::ZERO, 0.1, 20, 10, false);
        for y in 0..10 {
            *g.get_mut((12, y)).unwrap() = true;
        }
        let path = |end_x: f32| PlannedPath {
            waypoints: vec![Vec2::new(0.05, 0.55), Vec2::new(end_x, 0.55)],
            goal: Vec2::new(end_x, 0.55),
        };
        // Free ahead: the full 0.3 m.
        let mut p = path(0.45);
        extend_into_goal(&g, &mut p, 0.3);
        assert_eq!(p.waypoints.len(), 3);
        assert!((p.waypoints[2] - Vec2::new(0.75, 0.55)).length() < 1e-5);
        // The blocked column (from 1.2 m) 0.25 m ahead: the longest free third (0.2 m).
        let mut p = path(0.95);
        extend_into_goal(&g, &mut p, 0.3);
        assert!(
            (p.waypoints[2] - Vec2::new(1.15, 0.55)).length() < 1e-5,
            "{p:?}"
        );
        // Right before it: no extension.
        let mut p = path(1.15);
        extend_into_goal(&g, &mut p, 0.3);
        assert_eq!(p.waypoints.len(), 2);
    }
}
