//! `NativeVecEnv`: N environments stepped in parallel in Rust (the gymnasium class is
//! `usanet.LangNavVectorEnv`).

use std::path::PathBuf;

use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyString};

use usanet::env::{ActionScale, AutoresetMode, EnvError, EnvSpec, ResetOptions, VecEnv, VecStep};

use crate::convert::{
    action_of, action_value, describe, episode_choice, expected_action, info_columns, info_dict,
    obs_dict, reset_options, scale_of, space_json, spec_dict,
};
use crate::errors::{ErrorKind, guarded};
use crate::spec::{StopOverrides, apply_split, load_spec};

/// N environments stepped in parallel in Rust (auto-reset NEXT_STEP, SAME_STEP or DISABLED).
#[pyclass(module = "usanet._native")]
pub(crate) struct NativeVecEnv {
    env: VecEnv,
    spec: EnvSpec,
    /// How `step` takes continuous and waypoint actions.
    scale: ActionScale,
}

pub(crate) fn batch<'py>(
    py: Python<'py>,
    v: VecStep,
    spec: &EnvSpec,
    n: usize,
) -> PyResult<Bound<'py, PyAny>> {
    let (h, w) = (spec.sensor.height as usize, spec.sensor.width as usize);
    let n = n.min(v.env_index.len());
    let d = PyDict::new(py);
    let dim = v.goal_embedding.len().checked_div(n).unwrap_or(0);
    d.set_item("rgb", PyArray1::from_vec(py, v.rgb).reshape([n, h, w, 3])?)?;
    d.set_item(
        "depth",
        PyArray1::from_vec(py, v.depth_m).reshape([n, h, w, 1])?,
    )?;
    d.set_item("pose", PyArray1::from_vec(py, v.pose).reshape([n, 3])?)?;
    d.set_item(
        "goal",
        PyArray1::from_vec(py, v.goal_embedding).reshape([n, dim])?,
    )?;
    if spec.sensor.semantic {
        d.set_item(
            "semantic",
            PyArray1::from_vec(py, v.semantic).reshape([n, h, w, 1])?,
        )?;
    }
    if spec.sensor.class {
        d.set_item(
            "class",
            PyArray1::from_vec(py, v.class_id).reshape([n, h, w, 1])?,
        )?;
    }
    let infos = info_columns(py, &v.infos)?;
    let rewards: Vec<f64> = v.reward.iter().map(|r| f64::from(*r)).collect();
    let finals = v
        .finals
        .into_iter()
        .map(|f| Ok((f.env, obs_dict(py, f.observation)?, info_dict(py, &f.info)?)))
        .collect::<PyResult<Vec<_>>>()?;
    let t = (
        d,
        PyArray1::from_vec(py, rewards),
        PyArray1::from_vec(py, v.terminated),
        PyArray1::from_vec(py, v.truncated),
        infos,
        finals,
    );
    Ok(t.into_pyobject(py)?.into_any())
}

#[pymethods]
impl NativeVecEnv {
    #[new]
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (spec_path, num_envs, scene=None, scene_name=None, width=None, height=None, max_episode_steps=None, encoder=None, phrasings=None, autoreset_mode=None, goal=None, stop_hold_steps=None, success_on_arrival=None, split=None, action_scale=None))]
    fn new(
        py: Python<'_>,
        spec_path: PathBuf,
        num_envs: usize,
        scene: Option<PathBuf>,
        scene_name: Option<String>,
        width: Option<u32>,
        height: Option<u32>,
        max_episode_steps: Option<u32>,
        encoder: Option<String>,
        phrasings: Option<String>,
        autoreset_mode: Option<String>,
        goal: Option<String>,
        stop_hold_steps: Option<u32>,
        success_on_arrival: Option<bool>,
        split: Option<String>,
        action_scale: Option<String>,
    ) -> PyResult<Self> {
        let stop = StopOverrides {
            hold_steps: stop_hold_steps,
            on_arrival: success_on_arrival,
        };
        let (env, spec, scale) = guarded(py, || {
            let scale = scale_of(action_scale, &spec_path)?;
            let mode = match autoreset_mode {
                Some(name) => AutoresetMode::from_name(&name)?,
                None => AutoresetMode::default(),
            };
            let mut spec = load_spec(
                spec_path,
                scene,
                scene_name,
                (width, height),
                max_episode_steps,
                encoder,
                phrasings,
                stop,
            )?;
            apply_split(&mut spec, split)?;
            let env = VecEnv::new(spec.clone(), num_envs)?
                .with_autoreset(mode)
                .with_autoreset_goal(goal);
            Ok((env, spec, scale))
        })?;
        Ok(Self { env, spec, scale })
    }

    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        match self.env.envs().first() {
            Some(env) => spec_dict(py, env),
            None => Err(ErrorKind::Spec.err(py, "a vector env needs at least one env")),
        }
    }

    /// The spaces of one env (`NativeEnv.space_spec`; the first env's action bounds).
    fn space_spec(&self, py: Python<'_>) -> PyResult<String> {
        match self.env.envs().first() {
            Some(env) => space_json(py, &env.space_spec(self.scale)),
            None => Err(ErrorKind::Spec.err(py, "a vector env needs at least one env")),
        }
    }

    /// The autoreset mode's gymnasium value (`"NextStep"`, `"SameStep"`, `"Disabled"`).
    fn autoreset_mode(&self) -> &'static str {
        self.env.autoreset().gymnasium_name()
    }

    /// Which envs must be reset before they step (see `VecEnv::needs_reset`).
    fn needs_reset(&self) -> Vec<bool> {
        self.env.needs_reset().to_vec()
    }

    /// `(obs, rewards, terminated, truncated, infos, [])` with zero rewards, a row per reset
    /// env; `seeds` (one per env, each `None` or an int; `None`: no seeds) seeds them;
    /// `scene` (+ `scene_name`) switches every env's scene, `goal` fixes every env's goal
    /// text; `episodes`, one `(episode_json, episode_index)` pair per env (both `None`: a
    /// sampled episode), replays a fixed episode in each env; `mask` (one bool per env)
    /// resets only the envs where it is true (the rows are theirs, in order); `scenes` (one
    /// scene path or house name per env) switches each env to its own scene.
    #[pyo3(signature = (seeds=None, goal=None, scene=None, scene_name=None, episodes=None, mask=None, scenes=None))]
    #[allow(clippy::too_many_arguments)]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seeds: Option<Vec<Option<u64>>>,
        goal: Option<String>,
        scene: Option<PathBuf>,
        scene_name: Option<String>,
        episodes: Option<Vec<(Option<String>, Option<usize>)>>,
        mask: Option<Vec<bool>>,
        scenes: Option<Vec<PathBuf>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let n = self.env.len();
        let env = &mut self.env;
        let opts = reset_options(goal, scene, scene_name);
        let v = guarded(py, || {
            if let Some(path) = &opts.scene {
                // One scene load for every env; the resets below find it current.
                env.switch_scene(path.clone(), opts.scene_name.clone())?;
            }
            let each = match episodes {
                None => vec![opts.clone(); n],
                Some(eps) => eps
                    .into_iter()
                    .map(|(json, index)| {
                        Ok(ResetOptions {
                            episode: episode_choice(json, index)?,
                            ..opts.clone()
                        })
                    })
                    .collect::<Result<Vec<_>, EnvError>>()?,
            };
            let mut each = each;
            if let Some(scenes) = scenes {
                if scenes.len() != n {
                    return Err(EnvError::ResetBatchSize {
                        expected: n,
                        found: scenes.len(),
                    });
                }
                for (o, s) in each.iter_mut().zip(scenes) {
                    o.scene = Some(s);
                }
            }
            let seeds = seeds.unwrap_or_else(|| vec![None; n]);
            env.reset_masked(&seeds, &each, mask.as_deref())
        })?;
        batch(py, v, &self.spec, n)
    }

    /// One step of every env: `actions` holds one action per env, each as
    /// `NativeEnv.step` takes it. Returns `(obs, rewards, terminated, truncated, infos,
    /// finals)`, `finals` holding `(env, last_obs, last_info)` of every episode a SAME_STEP
    /// step ended and reset; a wrong count, type, shape or range raises
    /// `InvalidActionError` naming the env, a step of an ended env with autoreset DISABLED
    /// `ResetNeededError`.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let n = self.env.len();
        let mode = self.spec.action_mode;
        let bad = |found: String| {
            ErrorKind::InvalidAction.err(
                py,
                format!(
                    "invalid actions: expected a sequence of {n} actions (one per env), each \
                     {}; got {found}",
                    expected_action(mode)
                ),
            )
        };
        if actions.is_instance_of::<PyString>() || actions.is_instance_of::<PyBytes>() {
            return Err(bad(describe(actions)));
        }
        let items = actions
            .try_iter()
            .map_err(|_| bad(describe(actions)))?
            .collect::<PyResult<Vec<_>>>()?;
        if items.len() != n {
            let plural = if items.len() == 1 { "" } else { "s" };
            return Err(bad(format!("{} action{plural}", items.len())));
        }
        let values = items
            .iter()
            .enumerate()
            .map(|(i, a)| action_value(py, mode, a, &format!("actions[{i}]")))
            .collect::<PyResult<Vec<_>>>()?;
        let env = &mut self.env;
        let scale = self.scale;
        let v = guarded(py, || {
            let actions = env
                .envs()
                .iter()
                .zip(values)
                .enumerate()
                .map(|(i, (e, value))| {
                    action_of(e, scale, value).map_err(|err| match err {
                        EnvError::InvalidAction(m) => {
                            EnvError::InvalidAction(format!("actions[{i}]: {m}"))
                        }
                        other => other,
                    })
                })
                .collect::<Result<Vec<_>, EnvError>>()?;
            env.step(&actions)
        })?;
        batch(py, v, &self.spec, n)
    }
}
