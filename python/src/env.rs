//! `NativeEnv`: one environment (the gymnasium class is `usanet.LangNavEnv`), and the
//! action scaling functions of `usanet.ActionScaler`.

use std::path::PathBuf;

use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use usanet::env::{Action, ActionScale, ActionSpace, EnvError, EpisodeSet, NavEnv};

use crate::convert::{
    action_of, action_value, episode_choice, info_dict, obs_dict, reset_options, scale_of,
    space_json, spec_dict,
};
use crate::errors::guarded;
use crate::spec::{StopOverrides, apply_split, load_spec};

/// One environment (see `usanet.LangNavEnv` for the gymnasium class).
#[pyclass(module = "usanet._native")]
pub(crate) struct NativeEnv {
    env: NavEnv,
    /// How `step` takes continuous and waypoint actions.
    scale: ActionScale,
}

#[pymethods]
impl NativeEnv {
    #[new]
    #[pyo3(signature = (spec_path, scene=None, scene_name=None, width=None, height=None, max_episode_steps=None, encoder=None, phrasings=None, stop_hold_steps=None, success_on_arrival=None, split=None, action_scale=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        spec_path: PathBuf,
        scene: Option<PathBuf>,
        scene_name: Option<String>,
        width: Option<u32>,
        height: Option<u32>,
        max_episode_steps: Option<u32>,
        encoder: Option<String>,
        phrasings: Option<String>,
        stop_hold_steps: Option<u32>,
        success_on_arrival: Option<bool>,
        split: Option<String>,
        action_scale: Option<String>,
    ) -> PyResult<Self> {
        let stop = StopOverrides {
            hold_steps: stop_hold_steps,
            on_arrival: success_on_arrival,
        };
        let (env, scale) = guarded(py, || {
            let scale = scale_of(action_scale, &spec_path)?;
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
            Ok((NavEnv::new(spec)?, scale))
        })?;
        Ok(Self { env, scale })
    }

    /// The env's spaces ([`SpaceSpec`]) as JSON: `observation` (a list of `key`, `shape`,
    /// `dtype`, `low`, `high`), `action_mode`, `action_scale`, `action` and
    /// `physical_action` (`{"type": "discrete", "n": 4}` or `{"type": "box", "names",
    /// "low", "high"}`).
    fn space_spec(&self, py: Python<'_>) -> PyResult<String> {
        space_json(py, &self.env.space_spec(self.scale))
    }

    /// The physical action (an `int`, or `[a, b, stop]` with stop 1.0 or 0.0) of `action`, a
    /// value of the env's declared action space, checked as `step` checks it.
    fn to_physical<'py>(
        &self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let value = action_value(py, self.env.spec().action_mode, action, "action")?;
        let env = &self.env;
        let scale = self.scale;
        let a = guarded(py, || {
            let a = action_of(env, scale, value)?;
            env.check_action(&a)?;
            Ok(a)
        })?;
        let flag = |stop: bool| if stop { 1.0f32 } else { 0.0 };
        Ok(match a {
            Action::Discrete(d) => d.index().into_pyobject(py)?.into_any(),
            Action::Velocity {
                linear_mps,
                angular_radps,
                stop,
            } => vec![linear_mps, angular_radps, flag(stop)]
                .into_pyobject(py)?
                .into_any(),
            Action::Waypoint { x_m, y_m, stop } => {
                vec![x_m, y_m, flag(stop)].into_pyobject(py)?.into_any()
            }
        })
    }

    /// The normalised `[u, v, s]` (s 1 or -1) of a physical `[a, b, stop]` in the env's
    /// current bounds ([`ActionSpace::to_normalized`]).
    fn to_normalized(&self, action: [f32; 3]) -> [f32; 3] {
        let space = self.env.space_spec(self.scale).physical_action;
        let [u, v] = space.to_normalized([action[0], action[1]]);
        [u, v, if action[2] >= 0.5 { 1.0 } else { -1.0 }]
    }

    /// The env's settings: `id`, `width`, `height` (pixels), `embedding_dim`, `action_mode`,
    /// `max_linear_mps`, `max_angular_radps`, `max_depth_m`, `bounds_m` (the scene's floor
    /// `(xmin, ymin, xmax, ymax)`), `max_episode_steps`, `semantic`, `class`, `encoder`,
    /// `encoder_warning`.
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        spec_dict(py, &self.env)
    }

    /// Resets; `scene` (+ `scene_name`) switches the scene, `goal` fixes the goal text;
    /// `episode_json` (one episode as JSON) or `episode_index` (into the spec's set) replays
    /// an episode.
    #[pyo3(signature = (seed=None, goal=None, scene=None, scene_name=None, episode_json=None, episode_index=None))]
    #[allow(clippy::too_many_arguments)]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
        goal: Option<String>,
        scene: Option<PathBuf>,
        scene_name: Option<String>,
        episode_json: Option<String>,
        episode_index: Option<usize>,
    ) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyDict>)> {
        let env = &mut self.env;
        let mut opts = reset_options(goal, scene, scene_name);
        let (o, i) = guarded(py, || {
            opts.episode = episode_choice(episode_json, episode_index)?;
            env.reset(seed, &opts)
        })?;
        Ok((obs_dict(py, o)?, info_dict(py, &i)?))
    }

    /// One step with an action of the env's mode (physical units): an integer index for a
    /// discrete env (0 stop, 1 forward, 2 left, 3 right), `[linear_mps, angular_radps, stop]`
    /// for a continuous one, `[x_m, y_m, stop]` for a waypoint one (stop >= 0.5 ends the
    /// episode). Returns `(obs, reward, terminated, truncated, info)`; a wrong type, shape or
    /// range raises `InvalidActionError`, a step before reset `ResetNeededError`.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let value = action_value(py, self.env.spec().action_mode, action, "action")?;
        let env = &mut self.env;
        let scale = self.scale;
        let s = guarded(py, || {
            let action = action_of(env, scale, value)?;
            env.step(&action)
        })?;
        step_tuple(py, s)
    }

    /// Renders `frames` frames of the env's current camera with the env's renderer and nothing
    /// else (the renderer-alone figure of `python/examples/bench.py`): all channels, or with
    /// `depth_only` the first hit of every pixel only. The GIL is released meanwhile.
    #[pyo3(signature = (frames, depth_only=false))]
    fn render_frames(&self, py: Python<'_>, frames: usize, depth_only: bool) -> PyResult<()> {
        let env = &self.env;
        guarded(py, || {
            let camera = env
                .camera()
                .ok_or(EnvError::NeedsReset("render_frames before reset"))?;
            let renderer = env.context().renderer();
            let mut hits = vec![(0.0f32, 0u32); camera.intrinsics.pixel_count()];
            for _ in 0..frames {
                if depth_only {
                    renderer.render_depth_into(&camera, &mut hits);
                    std::hint::black_box(&hits);
                } else {
                    std::hint::black_box(renderer.render(&camera));
                }
            }
            Ok(())
        })
    }

    /// The expert's plan from the robot to the goal region: `(N, 2)` float32 waypoints
    /// (world frame, metres) on the spec's expert grid (exact field or USA-Net map).
    fn plan<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let env = &self.env;
        let path = guarded(py, || env.expert_plan())?;
        let n = path.waypoints.len();
        let flat: Vec<f32> = path.waypoints.iter().flat_map(|p| [p.x, p.y]).collect();
        Ok(PyArray1::from_vec(py, flat).reshape([n, 2])?.into_any())
    }

    /// The expert planner's name.
    fn planner_name(&self) -> String {
        self.env.expert_planner_name()
    }

    /// Category id -> label of the current scene (the `class` observation's table).
    fn class_labels(&self) -> Vec<(u32, String)> {
        let t = self.env.context().class_table();
        t.labels().iter().map(|(k, v)| (*k, v.clone())).collect()
    }

    /// Instance id -> `(label, category id)` of every object of the current scene (the
    /// `semantic` observation's table).
    fn instance_labels(&self) -> Vec<(u32, String, u32)> {
        let ctx = self.env.context();
        let t = ctx.class_table();
        ctx.scene()
            .objects
            .iter()
            .map(|o| {
                (
                    o.instance_id,
                    o.label.clone(),
                    t.class_of_instance(o.instance_id),
                )
            })
            .collect()
    }

    /// Draws `count` episodes with this env's reset sampling (episode i = `reset(seed + i)`)
    /// and writes them to `path` (gzipped JSON, Habitat's format, atomically).
    fn generate_episodes(
        &mut self,
        py: Python<'_>,
        path: PathBuf,
        count: usize,
        seed: u64,
    ) -> PyResult<()> {
        let env = &mut self.env;
        guarded(py, || EpisodeSet::generate(env, count, seed)?.write(&path))
    }

    /// Episodes in the spec's episode set (`task.episodes_file`; 0 without one).
    fn episode_count(&mut self, py: Python<'_>) -> PyResult<usize> {
        let env = &mut self.env;
        guarded(py, || Ok(env.episode_set()?.map_or(0, |s| s.len())))
    }
}

pub(crate) fn step_tuple<'py>(
    py: Python<'py>,
    s: usanet::env::StepResult,
) -> PyResult<Bound<'py, PyAny>> {
    let t = (
        obs_dict(py, s.observation)?,
        f64::from(s.reward),
        s.terminated,
        s.truncated,
        info_dict(py, &s.info)?,
    );
    Ok(t.into_pyobject(py)?.into_any())
}

/// The physical `[a, b]` of normalised `[u, v]` in the physical box `low`..`high`
/// ([`ActionSpace::to_physical`]; `usanet.ActionScaler`).
#[pyfunction]
pub(crate) fn action_to_physical(low: [f32; 3], high: [f32; 3], uv: [f32; 2]) -> [f32; 2] {
    physical_box(low, high).to_physical(uv)
}

/// The normalised `[u, v]` of physical `[a, b]` in the box `low`..`high`
/// ([`ActionSpace::to_normalized`]).
#[pyfunction]
pub(crate) fn action_from_physical(low: [f32; 3], high: [f32; 3], ab: [f32; 2]) -> [f32; 2] {
    physical_box(low, high).to_normalized(ab)
}

pub(crate) fn physical_box(low: [f32; 3], high: [f32; 3]) -> ActionSpace {
    ActionSpace::Box {
        names: ["a", "b", "stop"].map(String::from),
        low,
        high,
    }
}
