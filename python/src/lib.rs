//! `usanet._native`: the Rust side of the Python package (envs and the vector env). The
//! gymnasium classes live in the pure-Python package `usanet` on top.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, PoisonError};

use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyBool, PyBytes, PyDict, PyString, PyType};

use usanet::env::{
    Action, ActionMode, AutoresetMode, DiscreteAction, EnvError, EnvSpec, EpisodeChoice,
    EpisodeSet, HouseSplit, NavEnv, NavEpisode, Observation, ResetOptions, StepInfo, VecEnv,
    VecStep, encoder_from_name,
};
use usanet::eval::PhrasingSet;

mod mapping;

/// The exception families of `usanet.errors`: the classes are defined in Python (so that they
/// can derive from `gymnasium.error`) and raised from here.
#[derive(Clone, Copy, Debug)]
enum ErrorKind {
    Usanet,
    Spec,
    Scene,
    InvalidAction,
    Goal,
    ResetNeeded,
    Internal,
}

/// Every class of [`ErrorKind`], imported from `usanet.errors` on first use.
static ERROR_CLASSES: [PyOnceLock<Py<PyType>>; 7] = [const { PyOnceLock::new() }; 7];

impl ErrorKind {
    /// The class's name in `usanet.errors`.
    fn class_name(self) -> &'static str {
        match self {
            ErrorKind::Usanet => "UsanetError",
            ErrorKind::Spec => "SpecError",
            ErrorKind::Scene => "SceneError",
            ErrorKind::InvalidAction => "InvalidActionError",
            ErrorKind::Goal => "GoalError",
            ErrorKind::ResetNeeded => "ResetNeededError",
            ErrorKind::Internal => "InternalError",
        }
    }

    /// An exception of this family with `message`; a `RuntimeError` (with the import error
    /// as its cause) only if `usanet.errors` cannot be imported, i.e. a broken install.
    fn err(self, py: Python<'_>, message: impl Into<String>) -> PyErr {
        let message = message.into();
        let name = self.class_name();
        match ERROR_CLASSES[self as usize].import(py, "usanet.errors", name) {
            Ok(class) => PyErr::from_type(class.clone(), message),
            Err(cause) => {
                let e = PyRuntimeError::new_err(format!(
                    "{message} (raised as RuntimeError: cannot import usanet.errors.{name}; \
                     reinstall the usanet wheel)"
                ));
                e.set_cause(py, Some(cause));
                e
            }
        }
    }
}

fn to_py(py: Python<'_>, e: EnvError) -> PyErr {
    let msg = e.to_string();
    let kind = match e {
        EnvError::InvalidAction(_) | EnvError::BatchSize { .. } => ErrorKind::InvalidAction,
        EnvError::NeedsReset(_) => ErrorKind::ResetNeeded,
        EnvError::UnknownGoal { .. }
        | EnvError::UnresolvedGoal { .. }
        | EnvError::NoStart { .. }
        | EnvError::Unreachable { .. }
        | EnvError::ExpertNoPath { .. }
        | EnvError::Plan(_)
        | EnvError::Language(_) => ErrorKind::Goal,
        EnvError::MissingScene { .. }
        | EnvError::EpisodeSceneMissing { .. }
        | EnvError::Scene(_)
        | EnvError::Physics(_)
        | EnvError::Generate(_) => ErrorKind::Scene,
        EnvError::Sensor(_) | EnvError::Embed(_) | EnvError::Map(_) | EnvError::Store(_) => {
            ErrorKind::Usanet
        }
        _ => ErrorKind::Spec,
    };
    kind.err(py, msg)
}

/// This process's rayon pool and the id of the process that built it.
///
/// rayon's global pool is not fork-safe: a child forked after the parent used it (gymnasium's
/// `AsyncVectorEnv` with the default `fork` context) inherits the pool's state but none of its
/// threads, so the first parallel loop in the child waits forever. Every native call runs in
/// this pool instead, rebuilt on first use in each new process. The lock is only taken with
/// the GIL held, so a fork (which holds the GIL) never copies it locked.
static POOL: Mutex<Option<(u32, Arc<rayon::ThreadPool>)>> = Mutex::new(None);

/// The rayon pool of the current process (see [`POOL`]); `RAYON_NUM_THREADS` sets its size.
fn pool(py: Python<'_>) -> PyResult<Arc<rayon::ThreadPool>> {
    let pid = std::process::id();
    let mut slot = POOL.lock().unwrap_or_else(PoisonError::into_inner);
    if let Some((owner, pool)) = slot.as_ref()
        && *owner == pid
    {
        return Ok(pool.clone());
    }
    // A pool inherited through fork has no threads here: dropping it would signal them, so
    // it is leaked instead.
    if let Some(inherited) = slot.take() {
        std::mem::forget(inherited);
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .thread_name(|i| format!("usanet-{i}"))
        .build()
        .map(Arc::new)
        .map_err(|e| {
            ErrorKind::Internal.err(py, format!("cannot start the rayon thread pool: {e}"))
        })?;
    *slot = Some((pid, pool.clone()));
    Ok(pool)
}

/// Runs `f` without the GIL in this process's rayon pool, turning errors and panics into
/// Python exceptions.
fn guarded<T: Send>(py: Python<'_>, f: impl FnOnce() -> Result<T, EnvError> + Send) -> PyResult<T> {
    let pool = pool(py)?;
    py.detach(|| pool.install(|| catch_unwind(AssertUnwindSafe(f))))
        .map_err(|p| {
            let what = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            ErrorKind::Internal.err(py, format!("internal error (Rust panic): {what}"))
        })?
        .map_err(|e| to_py(py, e))
}

/// Reads a spec file with the Rust loader ([`EnvSpec::from_toml`], which requires a top-level
/// `id`); every error names the file (and the field).
fn spec_from_file(path: &Path) -> Result<EnvSpec, EnvError> {
    let text = std::fs::read_to_string(path).map_err(|source| EnvError::SpecIo {
        path: path.to_path_buf(),
        source,
    })?;
    let parse = |message: String| EnvError::SpecParse {
        path: path.to_path_buf(),
        message,
    };
    EnvSpec::from_toml(&text, path).map_err(|e| match e {
        EnvError::InvalidSpec {
            id,
            field,
            value,
            expected,
        } => parse(format!(
            "env `{id}`: field `{field}` = {value}: expected {expected}"
        )),
        other => other,
    })
}

/// The constructor's overrides of the spec's stopping rule (`task.stop_hold_steps`,
/// `task.success_on_arrival`).
#[derive(Clone, Copy, Debug, Default)]
struct StopOverrides {
    hold_steps: Option<u32>,
    on_arrival: Option<bool>,
}

/// The constructor's `split` (`"train"`, `"val"`, `"test"`) of a `[scene.houses]` spec.
fn apply_split(spec: &mut EnvSpec, split: Option<String>) -> Result<(), EnvError> {
    let Some(name) = split else {
        return Ok(());
    };
    let id = spec.id.clone();
    let Some(houses) = spec.scene.houses.as_mut() else {
        return Err(EnvError::InvalidSpec {
            id,
            field: "split",
            value: format!("{name:?}"),
            expected: "no split: only an env with [scene.houses] (e.g. LangNavHouses-v0) has \
                       house splits"
                .into(),
        });
    };
    houses.split = HouseSplit::from_name(&name, &id)?;
    Ok(())
}

/// The spec file with the constructor's overrides (`encoder`: `"minilm"` or `"hashed"`;
/// `phrasings`: `"train"` or `"heldout"`, the shipped set sampled goal texts come from).
#[allow(clippy::too_many_arguments)]
fn load_spec(
    spec_path: PathBuf,
    scene: Option<PathBuf>,
    scene_name: Option<String>,
    size: (Option<u32>, Option<u32>),
    max_episode_steps: Option<u32>,
    encoder: Option<String>,
    phrasings: Option<String>,
    stop: StopOverrides,
) -> Result<EnvSpec, EnvError> {
    let (width, height) = size;
    let mut spec = spec_from_file(&spec_path)?;
    if let Some(k) = stop.hold_steps {
        spec.task.stop_hold_steps = k;
    }
    if let Some(on) = stop.on_arrival {
        spec.task.success_on_arrival = on;
    }
    if let Some(name) = encoder {
        spec.encoder = encoder_from_name(&spec.id, &name)?;
    }
    if let Some(set) = phrasings {
        spec.task.phrasings = Some(
            serde_json::from_value::<PhrasingSet>(serde_json::Value::String(set.clone())).map_err(
                |_| EnvError::InvalidSpec {
                    id: spec.id.clone(),
                    field: "phrasings",
                    value: format!("{set:?}"),
                    expected: "\"train\" or \"heldout\"".into(),
                },
            )?,
        );
    }
    if let Some(s) = scene {
        spec = spec.with_scene(s, scene_name);
    }
    if let Some(w) = width {
        spec.sensor.width = w;
    }
    if let Some(h) = height {
        spec.sensor.height = h;
    }
    if let Some(m) = max_episode_steps {
        spec.max_episode_steps = m;
    }
    spec.validate()?;
    Ok(spec)
}

fn obs_dict<'py>(py: Python<'py>, o: Observation) -> PyResult<Bound<'py, PyDict>> {
    let (h, w) = (o.height as usize, o.width as usize);
    let d = PyDict::new(py);
    d.set_item("rgb", PyArray1::from_vec(py, o.rgb).reshape([h, w, 3])?)?;
    d.set_item(
        "depth",
        PyArray1::from_vec(py, o.depth_m).reshape([h, w, 1])?,
    )?;
    d.set_item("pose", PyArray1::from_vec(py, o.pose.to_vec()))?;
    d.set_item("goal", PyArray1::from_vec(py, o.goal_embedding))?;
    if let Some(ids) = o.semantic {
        d.set_item("semantic", PyArray1::from_vec(py, ids).reshape([h, w, 1])?)?;
    }
    if let Some(ids) = o.class_id {
        d.set_item("class", PyArray1::from_vec(py, ids).reshape([h, w, 1])?)?;
    }
    Ok(d)
}

/// The geodesic distance of an info, NaN where the goal region is unreachable (a float either
/// way, so that vector infos are float arrays).
fn geodesic_or_nan(i: &StepInfo) -> f64 {
    i.geodesic_distance_m.map_or(f64::NAN, f64::from)
}

fn info_dict<'py>(py: Python<'py>, i: &StepInfo) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("goal_text", &i.goal_text)?;
    d.set_item("goal_label", &i.goal_label)?;
    d.set_item("geodesic_distance_m", geodesic_or_nan(i))?;
    d.set_item("start_geodesic_distance_m", f64::from(i.start_geodesic_m))?;
    d.set_item("distance_to_goal_m", f64::from(i.distance_to_goal_m))?;
    d.set_item("collisions", i.collisions)?;
    d.set_item("contacts", i.contacts)?;
    d.set_item("step_contacts", i.step_contacts)?;
    d.set_item("success", i.success)?;
    d.set_item("spl", f64::from(i.spl))?;
    d.set_item("soft_spl", f64::from(i.soft_spl))?;
    d.set_item("episode_step", i.episode_step)?;
    d.set_item("path_length_m", f64::from(i.path_length_m))?;
    d.set_item("sim_time_s", f64::from(i.sim_time_s))?;
    d.set_item("true_pose", PyArray1::from_vec(py, i.true_pose.to_vec()))?;
    d.set_item(
        "reported_pose",
        PyArray1::from_vec(py, i.reported_pose.to_vec()),
    )?;
    d.set_item("scene_id", &i.scene_id)?;
    d.set_item("split", &i.split)?;
    Ok(d)
}

/// The infos of a batch as gymnasium's vector envs hold them: every key of [`info_dict`] as an
/// array over the envs, in the same order and with the dtypes `numpy.array` gives the values
/// of the single-env dicts (object arrays for the texts and the optional geodesic distance,
/// int64, bool, float64, `(n, 3)` float32 poses), each followed by its `_key` mask (every env
/// has every key). Built here rather than in Python: a step of 8 envs spent as long on the
/// 8 dicts and their transposition as the Rust step spends on its parallel work's tail.
fn info_columns<'py>(py: Python<'py>, infos: &[StepInfo]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let n = infos.len();
    let objects = |f: &dyn Fn(&StepInfo) -> PyResult<Bound<'py, PyAny>>| -> PyResult<_> {
        let v = infos
            .iter()
            .map(|i| f(i).map(Bound::unbind))
            .collect::<PyResult<Vec<Py<PyAny>>>>()?;
        Ok(PyArray1::from_vec(py, v).into_any())
    };
    let floats = |f: fn(&StepInfo) -> f32| {
        PyArray1::from_vec(py, infos.iter().map(|i| f64::from(f(i))).collect()).into_any()
    };
    let counts = |f: fn(&StepInfo) -> u32| {
        PyArray1::from_vec(py, infos.iter().map(|i| i64::from(f(i))).collect()).into_any()
    };
    let poses = |f: fn(&StepInfo) -> [f32; 3]| -> PyResult<Bound<'py, PyAny>> {
        let flat: Vec<f32> = infos.iter().flat_map(f).collect();
        Ok(PyArray1::from_vec(py, flat).reshape([n, 3])?.into_any())
    };
    let columns: [(&str, Bound<'py, PyAny>); 18] = [
        (
            "goal_text",
            objects(&|i| Ok(PyString::new(py, &i.goal_text).into_any()))?,
        ),
        (
            "goal_label",
            objects(&|i| Ok(PyString::new(py, &i.goal_label).into_any()))?,
        ),
        (
            "geodesic_distance_m",
            PyArray1::from_vec(py, infos.iter().map(geodesic_or_nan).collect()).into_any(),
        ),
        ("start_geodesic_distance_m", floats(|i| i.start_geodesic_m)),
        ("distance_to_goal_m", floats(|i| i.distance_to_goal_m)),
        ("collisions", counts(|i| i.collisions)),
        ("contacts", counts(|i| i.contacts)),
        ("step_contacts", counts(|i| i.step_contacts)),
        (
            "success",
            PyArray1::from_vec(py, infos.iter().map(|i| i.success).collect()).into_any(),
        ),
        ("spl", floats(|i| i.spl)),
        ("soft_spl", floats(|i| i.soft_spl)),
        ("episode_step", counts(|i| i.episode_step)),
        ("path_length_m", floats(|i| i.path_length_m)),
        ("sim_time_s", floats(|i| i.sim_time_s)),
        ("true_pose", poses(|i| i.true_pose)?),
        ("reported_pose", poses(|i| i.reported_pose)?),
        (
            "scene_id",
            objects(&|i| Ok(PyString::new(py, &i.scene_id).into_any()))?,
        ),
        (
            "split",
            objects(&|i| Ok(PyString::new(py, &i.split).into_any()))?,
        ),
    ];
    for (key, column) in columns {
        d.set_item(key, column)?;
        d.set_item(format!("_{key}"), PyArray1::from_vec(py, vec![true; n]))?;
    }
    Ok(d)
}

/// What an env of `mode` takes as one action, for error messages.
fn expected_action(mode: ActionMode) -> &'static str {
    match mode {
        ActionMode::Discrete => "an integer index: 0 (stop), 1 (forward), 2 (left) or 3 (right)",
        ActionMode::Continuous => {
            "3 finite numbers [linear_mps, angular_radps, stop (>= 0.5 stops)]"
        }
        ActionMode::Waypoint => "3 finite numbers [x_m, y_m, stop (>= 0.5 stops)]",
    }
}

/// At most 80 characters of `obj`'s repr and its type's name, for error messages.
fn describe(obj: &Bound<'_, PyAny>) -> String {
    let repr = obj
        .repr()
        .map(|r| r.to_string())
        .unwrap_or_else(|_| "<no repr>".into());
    let repr = match repr.char_indices().nth(80) {
        Some((cut, _)) => format!("{}...", &repr[..cut]),
        None => repr,
    };
    let type_name = obj
        .get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".into());
    format!("{repr} (type {type_name})")
}

/// The [`Action`] of a Python action for an env of `mode` (`what` names it in errors): an
/// integer index for a discrete env, 3 numbers `[linear_mps, angular_radps, stop]` for a
/// continuous one, `[x_m, y_m, stop]` for a waypoint one (stop >= 0.5 ends the episode).
/// Anything else raises `InvalidActionError` saying what was expected; ranges are checked
/// by the env's step.
fn action_from_py(
    py: Python<'_>,
    mode: ActionMode,
    action: &Bound<'_, PyAny>,
    what: &str,
) -> PyResult<Action> {
    let bad = || {
        ErrorKind::InvalidAction.err(
            py,
            format!(
                "invalid action: {what} = {} in a {}-action env: expected {}",
                describe(action),
                mode.name(),
                expected_action(mode)
            ),
        )
    };
    // The three numbers of a continuous or waypoint action, the last one as the stop flag.
    let three = || -> PyResult<(f32, f32, bool)> {
        if action.is_instance_of::<PyString>() || action.is_instance_of::<PyBytes>() {
            return Err(bad());
        }
        let [u, v, s]: [f32; 3] = action.extract().map_err(|_| bad())?;
        if !s.is_finite() {
            return Err(bad());
        }
        Ok((u, v, s >= 0.5))
    };
    match mode {
        ActionMode::Discrete => {
            if action.is_instance_of::<PyBool>() {
                return Err(bad());
            }
            let index: i64 = action.extract().map_err(|_| bad())?;
            DiscreteAction::from_index(index)
                .map(Action::Discrete)
                .map_err(|e| to_py(py, e))
        }
        ActionMode::Continuous => {
            let (linear_mps, angular_radps, stop) = three()?;
            Ok(Action::Velocity {
                linear_mps,
                angular_radps,
                stop,
            })
        }
        ActionMode::Waypoint => {
            let (x_m, y_m, stop) = three()?;
            Ok(Action::Waypoint { x_m, y_m, stop })
        }
    }
}

fn reset_options(
    goal: Option<String>,
    scene: Option<PathBuf>,
    scene_name: Option<String>,
) -> ResetOptions {
    ResetOptions {
        goal,
        goal_label: None,
        scene,
        scene_name,
        episode: None,
    }
}

/// The episode of a reset: a JSON object (one episode, Habitat's format) or an index into
/// the env's set.
fn episode_choice(
    episode_json: Option<String>,
    episode_index: Option<usize>,
) -> Result<Option<EpisodeChoice>, EnvError> {
    Ok(match (episode_json, episode_index) {
        (Some(text), _) => Some(EpisodeChoice::Episode(Box::new(NavEpisode::from_json(
            &text,
            std::path::Path::new("<reset options>"),
        )?))),
        (None, Some(i)) => Some(EpisodeChoice::Index(i)),
        (None, None) => None,
    })
}

/// One environment (see `usanet.LangNavEnv` for the gymnasium class).
#[pyclass(module = "usanet._native")]
struct NativeEnv {
    env: NavEnv,
}

#[pymethods]
impl NativeEnv {
    #[new]
    #[pyo3(signature = (spec_path, scene=None, scene_name=None, width=None, height=None, max_episode_steps=None, encoder=None, phrasings=None, stop_hold_steps=None, success_on_arrival=None, split=None))]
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
    ) -> PyResult<Self> {
        let stop = StopOverrides {
            hold_steps: stop_hold_steps,
            on_arrival: success_on_arrival,
        };
        let env = guarded(py, || {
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
            NavEnv::new(spec)
        })?;
        Ok(Self { env })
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
        let action = action_from_py(py, self.env.spec().action_mode, action, "action")?;
        let env = &mut self.env;
        let s = guarded(py, || env.step(&action))?;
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

fn step_tuple<'py>(py: Python<'py>, s: usanet::env::StepResult) -> PyResult<Bound<'py, PyAny>> {
    let t = (
        obs_dict(py, s.observation)?,
        f64::from(s.reward),
        s.terminated,
        s.truncated,
        info_dict(py, &s.info)?,
    );
    Ok(t.into_pyobject(py)?.into_any())
}

fn spec_dict<'py>(py: Python<'py>, env: &NavEnv) -> PyResult<Bound<'py, PyDict>> {
    let spec = env.spec();
    let dim = env.embedding_dim();
    let (lo, hi) = env.context().physics().bounds();
    let d = PyDict::new(py);
    d.set_item("bounds_m", (lo.x, lo.y, hi.x, hi.y))?;
    d.set_item("id", &spec.id)?;
    d.set_item("width", spec.sensor.width)?;
    d.set_item("height", spec.sensor.height)?;
    d.set_item("embedding_dim", dim)?;
    d.set_item("action_mode", spec.action_mode.name())?;
    d.set_item("max_linear_mps", spec.motion.max_linear_mps)?;
    d.set_item("max_angular_radps", spec.motion.max_angular_radps)?;
    d.set_item("max_depth_m", spec.sensor.max_depth_m)?;
    d.set_item("max_episode_steps", spec.max_episode_steps)?;
    d.set_item("semantic", spec.sensor.semantic)?;
    d.set_item("class", spec.sensor.class)?;
    d.set_item("stop_hold_steps", spec.task.stop_hold_steps)?;
    d.set_item("success_on_arrival", spec.task.success_on_arrival)?;
    let encoder = match spec.encoder {
        usanet::embed::EncoderConfig::MiniLm(_) => "minilm",
        usanet::embed::EncoderConfig::Hashed(_) => "hashed",
    };
    d.set_item("encoder", encoder)?;
    d.set_item(
        "encoder_warning",
        usanet::env::encoder_warning(&spec.id, &spec.encoder),
    )?;
    Ok(d)
}

/// N environments stepped in parallel in Rust (auto-reset NEXT_STEP, SAME_STEP or DISABLED).
#[pyclass(module = "usanet._native")]
struct NativeVecEnv {
    env: VecEnv,
    spec: EnvSpec,
}

fn batch<'py>(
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
    #[pyo3(signature = (spec_path, num_envs, scene=None, scene_name=None, width=None, height=None, max_episode_steps=None, encoder=None, phrasings=None, autoreset_mode=None, goal=None, stop_hold_steps=None, success_on_arrival=None, split=None))]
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
    ) -> PyResult<Self> {
        let stop = StopOverrides {
            hold_steps: stop_hold_steps,
            on_arrival: success_on_arrival,
        };
        let (env, spec) = guarded(py, || {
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
            Ok((env, spec))
        })?;
        Ok(Self { env, spec })
    }

    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        match self.env.envs().first() {
            Some(env) => spec_dict(py, env),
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
        let actions = items
            .iter()
            .enumerate()
            .map(|(i, a)| action_from_py(py, mode, a, &format!("actions[{i}]")))
            .collect::<PyResult<Vec<_>>>()?;
        let env = &mut self.env;
        let v = guarded(py, || env.step(&actions))?;
        batch(py, v, &self.spec, n)
    }
}

/// Reads an episode set (gzipped or plain JSON, Habitat's format) and returns it as JSON with
/// scene paths made absolute.
#[pyfunction]
fn read_episodes(py: Python<'_>, path: PathBuf) -> PyResult<String> {
    guarded(py, || {
        let set = EpisodeSet::read(&path)?;
        serde_json::to_string(&set).map_err(|e| EnvError::EpisodeFormat {
            path: path.clone(),
            field: "<root>".into(),
            message: e.to_string(),
        })
    })
}

/// `(id, max_episode_steps)` of an env spec file, read and checked with the Rust loader (the
/// same as the env's constructor): a missing, unreadable or malformed file raises `SpecError`
/// naming the file and the field.
#[pyfunction]
fn read_spec_header(py: Python<'_>, path: PathBuf) -> PyResult<(String, u32)> {
    guarded(py, || {
        let spec = spec_from_file(&path)?;
        Ok((spec.id, spec.max_episode_steps))
    })
}

/// The folders an env id is looked up in, `$USANET_ENVS_DIR`'s then `shipped`
/// ([`EnvSpec::search_dirs`], the CLI's rule).
#[pyfunction]
fn spec_search_dirs(shipped: PathBuf) -> Vec<PathBuf> {
    EnvSpec::search_dirs(&shipped)
}

/// The spec file of `id_or_path` (a `.toml` path, or an id looked up in
/// [`spec_search_dirs`]): [`EnvSpec::locate`], the CLI's rule; `SpecError` naming the folders
/// and the known ids otherwise.
#[pyfunction]
fn locate_spec(py: Python<'_>, id_or_path: String, shipped: PathBuf) -> PyResult<PathBuf> {
    guarded(py, || {
        EnvSpec::locate(&id_or_path, &EnvSpec::search_dirs(&shipped))
    })
}

/// A generated house (`usanet.generate_scene`): a dict of `name`, `preset`, `seed`, `rooms`
/// (`name`, `kind`, `area_m2`), `doors`, `objects` (`name`, `label`, `room`, `position`
/// `[x, y, z]` metres Z-up, `yaw` radians, `description`) and `triangles`; with `out`, also
/// written there as a Habitat scene dataset (`dataset_config`: its path).
#[pyfunction]
#[pyo3(signature = (preset, seed, out=None, force=false))]
fn generate_scene<'py>(
    py: Python<'py>,
    preset: String,
    seed: u64,
    out: Option<PathBuf>,
    force: bool,
) -> PyResult<Bound<'py, PyDict>> {
    use usanet::scene::generate::{GeneratorConfig, Preset, generate, write_dataset};
    let (scene, written) = guarded(py, || {
        let preset: Preset = preset.parse().map_err(|message: String| {
            usanet::scene::generate::GenerateError::Config {
                field: "preset".into(),
                message,
            }
        })?;
        let scene = generate(&GeneratorConfig::new(preset, seed))?;
        let written = match &out {
            Some(dir) => {
                Some(write_dataset(&scene, dir, force, &usanet::progress::Silent)?.dataset_config)
            }
            None => None,
        };
        Ok((scene, written))
    })?;
    let d = PyDict::new(py);
    d.set_item("name", &scene.name)?;
    d.set_item("preset", scene.config.preset.name())?;
    d.set_item("seed", scene.config.seed)?;
    let rooms = scene
        .layout
        .rooms
        .iter()
        .map(|r| {
            let room = PyDict::new(py);
            room.set_item("name", &r.name)?;
            let kind = serde_json::to_value(r.kind).ok();
            room.set_item(
                "kind",
                kind.as_ref().and_then(|k| k.as_str()).unwrap_or("room"),
            )?;
            let size = r.rect.max - r.rect.min;
            room.set_item("area_m2", size.x * size.y)?;
            Ok(room)
        })
        .collect::<PyResult<Vec<_>>>()?;
    d.set_item("rooms", rooms)?;
    d.set_item("doors", scene.layout.doors.len())?;
    let objects = scene
        .objects
        .iter()
        .map(|o| {
            let obj = PyDict::new(py);
            obj.set_item("name", &o.name)?;
            obj.set_item("label", &o.label)?;
            obj.set_item("room", &o.room)?;
            obj.set_item("position", o.translation.to_array().to_vec())?;
            obj.set_item("yaw", o.yaw)?;
            obj.set_item("description", &o.description)?;
            Ok(obj)
        })
        .collect::<PyResult<Vec<_>>>()?;
    d.set_item("objects", objects)?;
    d.set_item("triangles", scene.triangle_count())?;
    if let Some(path) = written {
        d.set_item("dataset_config", path)?;
    }
    Ok(d)
}

/// The house names of a split of a `[scene.houses]` spec file (`"val"`, `"test"`: every
/// house in index order; `"train"`, open-ended: the first `count`, default 100).
#[pyfunction]
#[pyo3(signature = (spec_path, split, count=None))]
fn split_houses(
    py: Python<'_>,
    spec_path: PathBuf,
    split: String,
    count: Option<u64>,
) -> PyResult<Vec<String>> {
    guarded(py, || {
        let mut spec = spec_from_file(&spec_path)?;
        apply_split(&mut spec, Some(split))?;
        let houses = spec.scene.houses.clone().unwrap_or_default();
        let n = count
            .or(houses.size(houses.split))
            .unwrap_or(100)
            .min(houses.size(houses.split).unwrap_or(u64::MAX));
        (0..n)
            .map(|i| Ok(houses.house(houses.split, i, &spec.id)?.name()))
            .collect()
    })
}

/// Raises a Rust panic inside a guarded call (tests that panics become exceptions).
#[pyfunction]
fn _panic_for_tests(py: Python<'_>) -> PyResult<()> {
    guarded(py, || -> Result<(), EnvError> {
        panic!("deliberate test panic")
    })
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<NativeEnv>()?;
    m.add_class::<NativeVecEnv>()?;
    m.add_function(wrap_pyfunction!(_panic_for_tests, m)?)?;
    m.add_function(wrap_pyfunction!(read_episodes, m)?)?;
    m.add_function(wrap_pyfunction!(read_spec_header, m)?)?;
    m.add_function(wrap_pyfunction!(spec_search_dirs, m)?)?;
    m.add_function(wrap_pyfunction!(locate_spec, m)?)?;
    m.add_function(wrap_pyfunction!(generate_scene, m)?)?;
    m.add_function(wrap_pyfunction!(split_houses, m)?)?;
    m.add_function(wrap_pyfunction!(mapping::rollout_mapping, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
