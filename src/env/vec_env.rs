//! [`VecEnv`]: N environments over one shared scene, stepped in parallel with rayon (whole
//! frames per thread when the envs share out evenly over the threads).

use std::sync::Arc;

use rayon::prelude::*;

use crate::Result;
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
}

impl VecStep {
    /// The batch of `steps`, in order: every observation buffer concatenated, the copies made
    /// in parallel (one env's part per task), so a batch costs its envs' steps and little more.
    fn gather(steps: Vec<EnvStep>) -> Self {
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
/// Auto-reset follows gymnasium's `NEXT_STEP` mode: the step after an env terminated or was
/// truncated resets it (its action is ignored, reward 0, flags false). Env `i` is seeded with
/// `seed + i`, so the batch equals N single envs with those seeds.
pub struct VecEnv {
    envs: Vec<NavEnv>,
    needs_reset: Vec<bool>,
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
        let envs = (0..n)
            .map(|i| {
                let s = spec.clone().with_seed(spec.seed.wrapping_add(i as u64));
                NavEnv::with_context(s, ctx.clone(), encoder.clone())
            })
            .collect();
        Self {
            envs,
            needs_reset: vec![true; n],
        }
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
        if let (Some(path), Some(first)) = (&options.scene, self.envs.first()) {
            let spec = first.spec().clone();
            let current = (spec.scene.path.clone(), spec.scene.name.clone());
            if current != (Some(path.clone()), options.scene_name.clone()) {
                let ctx = SceneContext::from_spec(
                    &spec.with_scene(path.clone(), options.scene_name.clone()),
                )?;
                for env in &mut self.envs {
                    env.switch_scene_with(
                        path.clone(),
                        options.scene_name.clone(),
                        Some(ctx.clone()),
                    )?;
                }
            }
        }
        self.reset_each(seed, &vec![options.clone(); n])
    }

    /// Resets env `i` with `options[i]` (and `seed + i` when a seed is given): e.g. a fixed
    /// episode per env ([`ResetOptions::episode`]). A scene named in the options is loaded by
    /// each env that names it (use [`Self::reset_with`] to switch every env at one load).
    ///
    /// # Errors
    /// [`EnvError::ResetBatchSize`] unless there is one options value per env; the first
    /// env's reset error.
    pub fn reset_each(&mut self, seed: Option<u64>, options: &[ResetOptions]) -> Result<VecStep> {
        let n = self.envs.len();
        if options.len() != n {
            return Err(EnvError::ResetBatchSize {
                expected: n,
                found: options.len(),
            }
            .into());
        }
        self.set_frame_parallelism();
        let results: Vec<Result<(Observation, StepInfo)>> = self
            .envs
            .par_iter_mut()
            .zip(options.par_iter())
            .enumerate()
            .map(|(i, (env, o))| env.reset(seed.map(|s| s.wrapping_add(i as u64)), o))
            .collect();
        let steps = results
            .into_iter()
            .map(|r| r.map(|(o, info)| (o, 0.0, false, false, info)))
            .collect::<Result<Vec<EnvStep>>>()?;
        self.needs_reset = vec![false; n];
        Ok(VecStep::gather(steps))
    }

    /// Steps every env with its action (or auto-resets it, see the type docs). Every action is
    /// validated before any env moves.
    ///
    /// # Errors
    /// [`EnvError::BatchSize`], [`EnvError::InvalidAction`], the first env's error.
    pub fn step(&mut self, actions: &[Action]) -> Result<VecStep> {
        let n = self.envs.len();
        if actions.len() != n {
            return Err(EnvError::BatchSize {
                expected: n,
                found: actions.len(),
            }
            .into());
        }
        for (i, (env, a)) in self.envs.iter().zip(actions).enumerate() {
            if !self.needs_reset[i] {
                env.check_action(a)
                    .map_err(|e| EnvError::InvalidAction(format!("env {i}: {e}")))?;
            }
        }
        self.set_frame_parallelism();
        let results: Vec<Result<EnvStep>> = self
            .envs
            .par_iter_mut()
            .zip(self.needs_reset.par_iter())
            .zip(actions.par_iter())
            .map(|((env, &reset), a)| {
                if reset {
                    env.reset(None, &ResetOptions::default())
                        .map(|(o, info)| (o, 0.0, false, false, info))
                } else {
                    env.step(a)
                        .map(|s| (s.observation, s.reward, s.terminated, s.truncated, s.info))
                }
            })
            .collect();
        let mut steps = Vec::with_capacity(n);
        for (i, r) in results.into_iter().enumerate() {
            let step = r?;
            self.needs_reset[i] = step.2 || step.3;
            steps.push(step);
        }
        Ok(VecStep::gather(steps))
    }
}
