//! [`VecEnv`]: N environments over one shared scene, stepped in parallel with rayon (whole
//! frames per thread when the envs share out evenly over the threads), with gymnasium's three
//! autoreset modes ([`AutoresetMode`]).

use std::path::PathBuf;
use std::sync::Arc;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::error::Result;
use crate::embed::Embedder;

use super::action::Action;
use super::context::SceneContext;
use super::encoder::encoder_for;
use super::error::EnvError;
use super::goal::ResetOptions;
use super::nav_env::NavEnv;
use super::observation::{Observation, StepInfo};
use super::spec::EnvSpec;

/// One env's step: observation, reward, terminated, truncated, info.
type EnvStep = (Observation, f32, bool, bool, StepInfo);

/// One batched step (or reset) of a [`VecEnv`].
///
/// # Shapes
/// `rgb`: `N x H x W x 3`; `depth_m`: `N x H x W`; `pose`: `N x 3`; `goal_embedding`:
/// `N x D`; `semantic`, `class_id`: `N x H x W` when on; the rest `N`.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct VecStep {
    /// RGB bytes of every env.
    pub rgb: Vec<u8>,
    /// Depth of every env, metres.
    pub depth_m: Vec<f32>,
    /// `[x, y, yaw]` of every env.
    pub pose: Vec<f32>,
    /// Goal embeddings.
    pub goal_embedding: Vec<f32>,
    /// Rewards (0 on reset steps).
    pub reward: Vec<f32>,
    /// Terminated flags.
    pub terminated: Vec<bool>,
    /// Truncated flags.
    pub truncated: Vec<bool>,
    /// Infos.
    pub infos: Vec<StepInfo>,
    /// Instance ids of every env, `N x H x W` (empty unless `sensor.semantic`).
    pub semantic: Vec<u32>,
    /// Category ids of every env, `N x H x W` (empty unless `sensor.class`).
    pub class_id: Vec<u32>,
    /// The env of each row: `0..N` for a step or a full reset, the reset envs (ascending) for
    /// a masked reset ([`VecEnv::reset_masked`]).
    pub env_index: Vec<usize>,
    /// [`AutoresetMode::SameStep`]: the last observation and info of every env whose episode
    /// ended in this step (its row then holds the new episode's first observation and info,
    /// its reward and flags are the ended episode's); empty otherwise.
    pub finals: Vec<FinalStep>,
}

/// The end of an episode that a [`AutoresetMode::SameStep`] step reset at once.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct FinalStep {
    /// The env (row) whose episode ended.
    pub env: usize,
    /// Its last observation (gymnasium's `info["final_obs"]`).
    pub observation: Observation,
    /// Its last info (gymnasium's `info["final_info"]`).
    pub info: StepInfo,
}

/// When a [`VecEnv`] resets an env whose episode ended: gymnasium 1.x's
/// `gymnasium.vector.AutoresetMode`, by the same names in snake case.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AutoresetMode {
    /// `NEXT_STEP` (gymnasium's default): the step after the end resets the env; that step's
    /// action is ignored, its reward is 0 and its flags false.
    #[default]
    NextStep,
    /// `SAME_STEP`: the step that ends an episode resets the env at once; the row holds the
    /// new episode's observation and the ended one's reward and flags, the last observation
    /// and info are in [`VecStep::finals`] (SB3's convention too).
    SameStep,
    /// `DISABLED`: never resets by itself; stepping an ended env is an error, the caller
    /// resets ended envs with [`VecEnv::reset_masked`].
    Disabled,
}

impl AutoresetMode {
    /// Every mode, in gymnasium's order.
    pub const ALL: [Self; 3] = [Self::NextStep, Self::SameStep, Self::Disabled];

    /// The mode's name as gymnasium's `AutoresetMode` value: `"NextStep"`, `"SameStep"`,
    /// `"Disabled"`.
    pub fn gymnasium_name(self) -> &'static str {
        match self {
            Self::NextStep => "NextStep",
            Self::SameStep => "SameStep",
            Self::Disabled => "Disabled",
        }
    }

    /// The mode of a name: gymnasium's value (`"NextStep"`), its member name (`"NEXT_STEP"`)
    /// or snake case (`"next_step"`), case-insensitive.
    ///
    /// # Errors
    /// [`EnvError::InvalidSpec`] (field `autoreset_mode`) naming the accepted values.
    pub fn from_name(name: &str) -> Result<Self, EnvError> {
        let key: String = name
            .chars()
            .filter(|c| *c != '_')
            .flat_map(char::to_lowercase)
            .collect();
        Self::ALL
            .into_iter()
            .find(|m| m.gymnasium_name().to_lowercase() == key)
            .ok_or_else(|| EnvError::InvalidSpec {
                id: "<vector env>".into(),
                field: "autoreset_mode",
                value: format!("{name:?}"),
                expected: "\"NextStep\", \"SameStep\" or \"Disabled\" (gymnasium's \
                           AutoresetMode)"
                    .into(),
            })
    }
}

impl VecStep {
    /// The batch of `steps`, in order: every observation buffer concatenated, the copies made
    /// in parallel (one env's part per task), so a batch costs its envs' steps and little more.
    fn gather(steps: Vec<EnvStep>, env_index: Vec<usize>, finals: Vec<FinalStep>) -> Self {
        let rgb = concat(&steps, |o| &o.rgb);
        let depth_m = concat(&steps, |o| &o.depth_m);
        let pose = concat(&steps, |o| &o.pose);
        let goal_embedding = concat(&steps, |o| &o.goal_embedding);
        let semantic = concat(&steps, |o| o.semantic.as_deref().unwrap_or(&[]));
        let class_id = concat(&steps, |o| o.class_id.as_deref().unwrap_or(&[]));
        let n = steps.len();
        let mut out = Self {
            rgb,
            depth_m,
            pose,
            goal_embedding,
            reward: Vec::with_capacity(n),
            terminated: Vec::with_capacity(n),
            truncated: Vec::with_capacity(n),
            infos: Vec::with_capacity(n),
            semantic,
            class_id,
            env_index,
            finals,
        };
        for (_, reward, terminated, truncated, info) in steps {
            out.reward.push(reward);
            out.terminated.push(terminated);
            out.truncated.push(truncated);
            out.infos.push(info);
        }
        out
    }
}

/// `part` of every step's observation, concatenated in order; parts of one length (one spec, so
/// always) are copied in parallel into a buffer allocated once.
fn concat<T, F>(steps: &[EnvStep], part: F) -> Vec<T>
where
    T: Copy + Default + Send + Sync,
    F: Fn(&Observation) -> &[T] + Sync,
{
    let len = steps.first().map_or(0, |s| part(&s.0).len());
    if len == 0 || steps.iter().any(|s| part(&s.0).len() != len) {
        return steps
            .iter()
            .flat_map(|s| part(&s.0).iter().copied())
            .collect();
    }
    let mut out = vec![T::default(); len * steps.len()];
    out.par_chunks_mut(len)
        .zip(steps.par_iter())
        .for_each(|(dst, s)| dst.copy_from_slice(part(&s.0)));
    out
}

/// N [`NavEnv`]s sharing one [`SceneContext`], stepped in parallel.
///
/// Auto-reset follows one of gymnasium's modes ([`AutoresetMode`], `NEXT_STEP` unless
/// [`Self::with_autoreset`] says otherwise): with `NEXT_STEP` the step after an env terminated
/// or was truncated resets it (its action is ignored, reward 0, flags false). Env `i` is
/// seeded with `seed + i`, so the batch equals N single envs with those seeds. Autoresets
/// draw a fresh episode with [`Self::with_autoreset_goal`]'s goal (none: a sampled goal).
pub struct VecEnv {
    envs: Vec<NavEnv>,
    needs_reset: Vec<bool>,
    autoreset: AutoresetMode,
    autoreset_options: ResetOptions,
}

impl std::fmt::Debug for VecEnv {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("VecEnv")
            .field("n", &self.envs.len())
            .finish()
    }
}

impl VecEnv {
    /// `n` envs of `spec` (env `i` with seed `spec.seed + i`), one scene load.
    ///
    /// # Errors
    /// As [`NavEnv::new`].
    pub fn new(spec: EnvSpec, n: usize) -> Result<Self> {
        spec.validate()?;
        let encoder = encoder_for(&spec.id, &spec.encoder)?;
        let ctx = SceneContext::from_spec(&spec)?;
        Ok(Self::with_context(spec, ctx, encoder, n))
    }

    /// `n` envs over a shared context and encoder.
    pub fn with_context(
        spec: EnvSpec,
        ctx: Arc<SceneContext>,
        encoder: Arc<dyn Embedder>,
        n: usize,
    ) -> Self {
        // One cache of built houses for every env (each draws its own houses).
        let houses = spec
            .scene
            .houses
            .as_ref()
            .map(|h| Arc::new(super::houses::HouseCache::new(h.cache_houses)));
        let envs = (0..n)
            .map(|i| {
                let s = spec.clone().with_seed(spec.seed.wrapping_add(i as u64));
                let mut env = NavEnv::with_context(s, ctx.clone(), encoder.clone());
                if let Some(cache) = &houses {
                    env.set_house_cache(cache.clone());
                }
                env
            })
            .collect();
        Self {
            envs,
            needs_reset: vec![true; n],
            autoreset: AutoresetMode::default(),
            autoreset_options: ResetOptions::default(),
        }
    }

    /// The same envs with autoreset `mode`.
    pub fn with_autoreset(mut self, mode: AutoresetMode) -> Self {
        self.autoreset = mode;
        self
    }

    /// The same envs, whose autoresets fix the goal text `goal` (as a single env's resets
    /// with `ResetOptions::goal`); `None`: a sampled goal (or the spec's `task.goal`).
    pub fn with_autoreset_goal(mut self, goal: Option<String>) -> Self {
        self.autoreset_options.goal = goal;
        self
    }

    /// The autoreset mode.
    pub fn autoreset(&self) -> AutoresetMode {
        self.autoreset
    }

    /// Which envs must be reset before they step: with `NEXT_STEP`, those the next step will
    /// reset; with `DISABLED`, those a step would refuse.
    pub fn needs_reset(&self) -> &[bool] {
        &self.needs_reset
    }

    /// Number of envs.
    pub fn len(&self) -> usize {
        self.envs.len()
    }

    /// Whether there are no envs.
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// The envs.
    pub fn envs(&self) -> &[NavEnv] {
        &self.envs
    }

    /// Whole frames per thread when the envs share out evenly over the threads, or there are
    /// many of them (every thread renders frames of its own envs, no barrier per frame); tile
    /// rows in parallel otherwise (fewer envs than threads, or an uneven share that would leave
    /// threads idle). Either way every frame is the same, bit for bit.
    fn set_frame_parallelism(&mut self) {
        let (n, threads) = (self.envs.len(), rayon::current_num_threads().max(1));
        let whole_frames = n >= threads && (n % threads == 0 || n >= 4 * threads);
        let parallel = !whole_frames;
        for env in &mut self.envs {
            env.set_parallel_render(parallel);
        }
    }

    /// Resets every env (env `i` with `seed + i` when a seed is given).
    ///
    /// # Errors
    /// The first env's reset error.
    pub fn reset(&mut self, seed: Option<u64>) -> Result<VecStep> {
        self.reset_with(seed, &ResetOptions::default())
    }

    /// Resets every env with `options` (a scene switch loads the scene once for all envs;
    /// a goal text applies to every env).
    ///
    /// # Errors
    /// Scene loading errors, the first env's reset error.
    pub fn reset_with(&mut self, seed: Option<u64>, options: &ResetOptions) -> Result<VecStep> {
        let n = self.envs.len();
        if let Some(path) = &options.scene {
            self.switch_scene(path.clone(), options.scene_name.clone())?;
        }
        self.reset_each(seed, &vec![options.clone(); n])
    }

    /// Switches every env to the scene at `path` (`name` inside a dataset) at one load, unless
    /// it is the current one; every env must be reset next.
    ///
    /// # Errors
    /// Scene loading errors.
    pub fn switch_scene(&mut self, path: PathBuf, name: Option<String>) -> Result<()> {
        let Some(first) = self.envs.first() else {
            return Ok(());
        };
        let spec = first.spec().clone();
        let current = (spec.scene.path.clone(), spec.scene.name.clone());
        if current != (Some(path.clone()), name.clone()) {
            let ctx = SceneContext::from_spec(&spec.with_scene(path.clone(), name.clone()))?;
            for env in &mut self.envs {
                env.switch_scene_with(path.clone(), name.clone(), Some(ctx.clone()))?;
            }
            self.needs_reset = vec![true; self.envs.len()];
        }
        Ok(())
    }

    /// Resets env `i` with `options[i]` (and `seed + i` when a seed is given): e.g. a fixed
    /// episode per env ([`ResetOptions::episode`]). A scene named in the options is loaded by
    /// each env that names it (use [`Self::reset_with`] to switch every env at one load).
    ///
    /// # Errors
    /// [`EnvError::ResetBatchSize`] unless there is one options value per env; the first
    /// env's reset error.
    pub fn reset_each(&mut self, seed: Option<u64>, options: &[ResetOptions]) -> Result<VecStep> {
        let seeds: Vec<Option<u64>> = (0..self.envs.len())
            .map(|i| seed.map(|s| s.wrapping_add(i as u64)))
            .collect();
        self.reset_masked(&seeds, options, None)
    }

    /// Resets env `i` with seed `seeds[i]` and `options[i]` where `mask` is `None` or
    /// `mask[i]` is true (gymnasium's `reset(options={"reset_mask": mask})`, the way to reset
    /// ended envs with [`AutoresetMode::Disabled`]); the other envs are left as they are. The
    /// batch holds the reset envs only, in order ([`VecStep::env_index`]).
    ///
    /// # Errors
    /// [`EnvError::ResetBatchSize`] unless `seeds`, `options` and `mask` hold one value per
    /// env; [`EnvError::InvalidSpec`] (field `reset_mask`) for a mask without any env; the
    /// first env's reset error.
    pub fn reset_masked(
        &mut self,
        seeds: &[Option<u64>],
        options: &[ResetOptions],
        mask: Option<&[bool]>,
    ) -> Result<VecStep> {
        let n = self.envs.len();
        for found in [
            Some(seeds.len()),
            Some(options.len()),
            mask.map(<[bool]>::len),
        ]
        .into_iter()
        .flatten()
        {
            if found != n {
                return Err(EnvError::ResetBatchSize { expected: n, found });
            }
        }
        let chosen = |i: usize| mask.is_none_or(|m| m[i]);
        let env_index: Vec<usize> = (0..n).filter(|&i| chosen(i)).collect();
        if env_index.is_empty() {
            return Err(EnvError::InvalidSpec {
                id: "<vector env>".into(),
                field: "reset_mask",
                value: format!("{mask:?}"),
                expected: "at least one env to reset (a true value)".into(),
            });
        }
        self.set_frame_parallelism();
        let results: Vec<Option<Result<(Observation, StepInfo)>>> = self
            .envs
            .par_iter_mut()
            .zip(seeds.par_iter())
            .zip(options.par_iter())
            .enumerate()
            .map(|(i, ((env, seed), o))| chosen(i).then(|| env.reset(*seed, o)))
            .collect();
        let steps = results
            .into_iter()
            .flatten()
            .map(|r| r.map(|(o, info)| (o, 0.0, false, false, info)))
            .collect::<Result<Vec<EnvStep>>>()?;
        for &i in &env_index {
            self.needs_reset[i] = false;
        }
        Ok(VecStep::gather(steps, env_index, Vec::new()))
    }

    /// Steps every env with its action (or auto-resets it, see [`AutoresetMode`]). Every
    /// action is validated before any env moves.
    ///
    /// # Errors
    /// [`EnvError::BatchSize`], [`EnvError::InvalidAction`]; [`EnvError::NeedsReset`] with
    /// [`AutoresetMode::Disabled`] when an ended env has not been reset; the first env's error.
    pub fn step(&mut self, actions: &[Action]) -> Result<VecStep> {
        let n = self.envs.len();
        if actions.len() != n {
            return Err(EnvError::BatchSize {
                expected: n,
                found: actions.len(),
            });
        }
        let mode = self.autoreset;
        if mode != AutoresetMode::NextStep && self.needs_reset.iter().any(|&r| r) {
            return Err(EnvError::NeedsReset(
                "a step of an env whose episode ended (or was never reset): with autoreset \
                 DISABLED, reset ended envs with reset(options={\"reset_mask\": ...})",
            ));
        }
        for (i, (env, a)) in self.envs.iter().zip(actions).enumerate() {
            if !self.needs_reset[i] {
                env.check_action(a)
                    .map_err(|e| EnvError::InvalidAction(format!("env {i}: {e}")))?;
            }
        }
        self.set_frame_parallelism();
        let again = &self.autoreset_options;
        let results: Vec<Result<(EnvStep, Option<FinalStep>)>> = self
            .envs
            .par_iter_mut()
            .zip(self.needs_reset.par_iter())
            .zip(actions.par_iter())
            .enumerate()
            .map(|(i, ((env, &reset), a))| {
                if reset {
                    return env
                        .reset(None, again)
                        .map(|(o, info)| ((o, 0.0, false, false, info), None));
                }
                let s = env.step(a)?;
                let step = (s.observation, s.reward, s.terminated, s.truncated, s.info);
                if mode == AutoresetMode::SameStep && (step.2 || step.3) {
                    let (o, info) = env.reset(None, again)?;
                    let last = FinalStep {
                        env: i,
                        observation: step.0,
                        info: step.4,
                    };
                    return Ok(((o, step.1, step.2, step.3, info), Some(last)));
                }
                Ok((step, None))
            })
            .collect();
        let mut steps = Vec::with_capacity(n);
        let mut finals = Vec::new();
        for (i, r) in results.into_iter().enumerate() {
            let (step, last) = r?;
            self.needs_reset[i] = last.is_none() && (step.2 || step.3);
            finals.extend(last);
            steps.push(step);
        }
        Ok(VecStep::gather(steps, (0..n).collect(), finals))
    }
}
