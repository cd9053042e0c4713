//! `usanet._native`: the Rust side of the Python package (envs and the vector env). The
//! gymnasium classes live in the pure-Python package `usanet` on top.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;
use std::sync::{Arc, Mutex, PoisonError};

use numpy::{PyArray1, PyArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use usanet::env::{
    Action, DiscreteAction, EnvError, EnvSpec, EpisodeChoice, EpisodeSet, NavEnv, NavEpisode,
    Observation, ResetOptions, StepInfo, VecEnv, VecStep, encoder_from_name,
};

create_exception!(
    _native,
    UsanetError,
    PyException,
    "Base of every usanet error."
);
create_exception!(
    _native,
    SpecError,
    UsanetError,
    "An env spec is missing or invalid."
);
create_exception!(
    _native,
    SceneError,
    UsanetError,
    "A scene could not be loaded or built."
);
create_exception!(
    _native,
    InvalidActionError,
    UsanetError,
    "An action is NaN, out of range, of the wrong mode or shape."
);
create_exception!(
    _native,
    GoalError,
    UsanetError,
    "A goal text names no object of the scene."
);
create_exception!(
    _native,
    ResetNeededError,
    UsanetError,
    "step() before reset() or after the episode ended."
);
create_exception!(
    _native,
    InternalError,
    UsanetError,
    "A bug in usanet (a Rust panic, caught)."
);

fn to_py(e: usanet::Error) -> PyErr {
    let msg = e.to_string();
    match e {
        usanet::Error::Env(env) => match env {
            EnvError::InvalidAction(_) | EnvError::BatchSize { .. } => {
                InvalidActionError::new_err(msg)
            }
            EnvError::NeedsReset(_) => ResetNeededError::new_err(msg),
            EnvError::UnknownGoal { .. }
            | EnvError::NoStart { .. }
            | EnvError::ExpertNoPath { .. } => GoalError::new_err(msg),
            EnvError::MissingScene { .. } => SceneError::new_err(msg),
            _ => SpecError::new_err(msg),
        },
        usanet::Error::Scene(_) | usanet::Error::Physics(_) | usanet::Error::Generate(_) => {
            SceneError::new_err(msg)
        }
        usanet::Error::Plan(_) => GoalError::new_err(msg),
        _ => UsanetError::new_err(msg),
    }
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
fn pool(_py: Python<'_>) -> PyResult<Arc<rayon::ThreadPool>> {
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
        .map_err(|e| InternalError::new_err(format!("cannot start the rayon thread pool: {e}")))?;
    *slot = Some((pid, pool.clone()));
    Ok(pool)
}

/// Runs `f` without the GIL in this process's rayon pool, turning errors and panics into
/// Python exceptions.
fn guarded<T: Send>(py: Python<'_>, f: impl FnOnce() -> usanet::Result<T> + Send) -> PyResult<T> {
    let pool = pool(py)?;
    py.detach(|| pool.install(|| catch_unwind(AssertUnwindSafe(f))))
        .map_err(|p| {
            let what = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            InternalError::new_err(format!("internal error (Rust panic): {what}"))
        })?
        .map_err(to_py)
}

/// The spec file with the constructor's overrides (`encoder`: `"minilm"` or `"hashed"`).
fn load_spec(
    spec_path: PathBuf,
    scene: Option<PathBuf>,
    scene_name: Option<String>,
    size: (Option<u32>, Option<u32>),
    max_episode_steps: Option<u32>,
    encoder: Option<String>,
) -> usanet::Result<EnvSpec> {
    let (width, height) = size;
    let mut spec = EnvSpec::from_file(&spec_path)?;
    if let Some(name) = encoder {
        spec.encoder = encoder_from_name(&spec.id, &name)?;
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

fn info_dict<'py>(py: Python<'py>, i: &StepInfo) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("goal_text", &i.goal_text)?;
    d.set_item("goal_label", &i.goal_label)?;
    d.set_item("geodesic_distance", i.geodesic_distance_m.map(f64::from))?;
    d.set_item("start_geodesic_distance", f64::from(i.start_geodesic_m))?;
    d.set_item("distance_to_goal", f64::from(i.distance_to_goal_m))?;
    d.set_item("collisions", i.collisions)?;
    d.set_item("contacts", i.contacts)?;
    d.set_item("step_contacts", i.step_contacts)?;
    d.set_item("success", i.success)?;
    d.set_item("spl", f64::from(i.spl))?;
    d.set_item("soft_spl", f64::from(i.soft_spl))?;
    d.set_item("episode_step", i.episode_step)?;
    d.set_item("path_length", f64::from(i.path_length_m))?;
    d.set_item("sim_time", f64::from(i.sim_time_s))?;
    d.set_item("true_pose", PyArray1::from_vec(py, i.true_pose.to_vec()))?;
    d.set_item(
        "reported_pose",
        PyArray1::from_vec(py, i.reported_pose.to_vec()),
    )?;
    Ok(d)
}

fn velocity(a: [f32; 3]) -> Action {
    Action::Velocity {
        linear_mps: a[0],
        angular_radps: a[1],
        stop: a[2] >= 0.5,
    }
}

fn waypoint(a: [f32; 3]) -> Action {
    Action::Waypoint {
        x_m: a[0],
        y_m: a[1],
        stop: a[2] >= 0.5,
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
) -> usanet::Result<Option<EpisodeChoice>> {
    Ok(match (episode_json, episode_index) {
        (Some(text), _) => Some(EpisodeChoice::Episode(Box::new(NavEpisode::from_json(
            &text,
            std::path::Path::new("<reset options>"),
        )?))),
        (None, Some(i)) => Some(EpisodeChoice::Index(i)),
        (None, None) => None,
    })
}

fn discrete(a: i64) -> usanet::Result<Action> {
    Ok(Action::Discrete(DiscreteAction::from_index(a)?))
}

/// One environment (see `usanet.LangNavEnv` for the gymnasium class).
#[pyclass(module = "usanet._native")]
struct NativeEnv {
    env: NavEnv,
}

#[pymethods]
impl NativeEnv {
    #[new]
    #[pyo3(signature = (spec_path, scene=None, scene_name=None, width=None, height=None, max_episode_steps=None, encoder=None))]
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
    ) -> PyResult<Self> {
        let env = guarded(py, || {
            NavEnv::new(load_spec(
                spec_path,
                scene,
                scene_name,
                (width, height),
                max_episode_steps,
                encoder,
            )?)
        })?;
        Ok(Self { env })
    }

    /// `(width, height, embedding_dim, action_mode, max_linear, max_angular, max_depth,
    /// max_episode_steps, id)`.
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

    /// Discrete step: 0 stop, 1 forward, 2 left, 3 right.
    fn step_discrete<'py>(&mut self, py: Python<'py>, action: i64) -> PyResult<Bound<'py, PyAny>> {
        let env = &mut self.env;
        let s = guarded(py, || env.step(&discrete(action)?))?;
        step_tuple(py, s)
    }

    /// Continuous step: `[linear_mps, angular_radps, stop (>= 0.5)]`.
    fn step_velocity<'py>(
        &mut self,
        py: Python<'py>,
        action: [f32; 3],
    ) -> PyResult<Bound<'py, PyAny>> {
        let env = &mut self.env;
        let s = guarded(py, || env.step(&velocity(action)))?;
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
        guarded(py, || {
            Ok(EpisodeSet::generate(env, count, seed)?.write(&path)?)
        })
    }

    /// Episodes in the spec's episode set (`task.episodes_file`; 0 without one).
    fn episode_count(&mut self, py: Python<'_>) -> PyResult<usize> {
        let env = &mut self.env;
        guarded(py, || Ok(env.episode_set()?.map_or(0, |s| s.len())))
    }

    /// Waypoint step: `[x_m, y_m, stop (>= 0.5)]`.
    fn step_waypoint<'py>(
        &mut self,
        py: Python<'py>,
        action: [f32; 3],
    ) -> PyResult<Bound<'py, PyAny>> {
        let env = &mut self.env;
        let s = guarded(py, || env.step(&waypoint(action)))?;
        step_tuple(py, s)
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
    d.set_item("bounds", (lo.x, lo.y, hi.x, hi.y))?;
    d.set_item("id", &spec.id)?;
    d.set_item("width", spec.sensor.width)?;
    d.set_item("height", spec.sensor.height)?;
    d.set_item("embedding_dim", dim)?;
    d.set_item("action_mode", spec.action_mode.name())?;
    d.set_item("max_linear", spec.motion.max_linear_mps)?;
    d.set_item("max_angular", spec.motion.max_angular_radps)?;
    d.set_item("max_depth", spec.sensor.max_depth_m)?;
    d.set_item("max_episode_steps", spec.max_episode_steps)?;
    d.set_item("semantic", spec.sensor.semantic)?;
    d.set_item("class", spec.sensor.class)?;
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

/// N environments stepped in parallel in Rust (auto-reset NEXT_STEP).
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
    let infos = PyList::empty(py);
    for i in &v.infos {
        infos.append(info_dict(py, i)?)?;
    }
    let rewards: Vec<f64> = v.reward.iter().map(|r| f64::from(*r)).collect();
    let t = (
        d,
        PyArray1::from_vec(py, rewards),
        PyArray1::from_vec(py, v.terminated),
        PyArray1::from_vec(py, v.truncated),
        infos,
    );
    Ok(t.into_pyobject(py)?.into_any())
}

#[pymethods]
impl NativeVecEnv {
    #[new]
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (spec_path, num_envs, scene=None, scene_name=None, width=None, height=None, max_episode_steps=None, encoder=None))]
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
    ) -> PyResult<Self> {
        let (env, spec) = guarded(py, || {
            let spec = load_spec(
                spec_path,
                scene,
                scene_name,
                (width, height),
                max_episode_steps,
                encoder,
            )?;
            Ok((VecEnv::new(spec.clone(), num_envs)?, spec))
        })?;
        Ok(Self { env, spec })
    }

    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        match self.env.envs().first() {
            Some(env) => spec_dict(py, env),
            None => Err(SpecError::new_err("a vector env needs at least one env")),
        }
    }

    /// `(obs, rewards, terminated, truncated, infos)` with zero rewards; `scene` (+
    /// `scene_name`) switches every env's scene, `goal` fixes every env's goal text;
    /// `episodes`, one `(episode_json, episode_index)` pair per env (both `None`: a sampled
    /// episode), replays a fixed episode in each env.
    #[pyo3(signature = (seed=None, goal=None, scene=None, scene_name=None, episodes=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
        goal: Option<String>,
        scene: Option<PathBuf>,
        scene_name: Option<String>,
        episodes: Option<Vec<(Option<String>, Option<usize>)>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let n = self.env.len();
        let env = &mut self.env;
        let opts = reset_options(goal, scene, scene_name);
        let v = guarded(py, || match episodes {
            None => env.reset_with(seed, &opts),
            Some(eps) => {
                let each = eps
                    .into_iter()
                    .map(|(json, index)| {
                        Ok(ResetOptions {
                            episode: episode_choice(json, index)?,
                            ..opts.clone()
                        })
                    })
                    .collect::<usanet::Result<Vec<_>>>()?;
                env.reset_each(seed, &each)
            }
        })?;
        batch(py, v, &self.spec, n)
    }

    fn step_waypoint<'py>(
        &mut self,
        py: Python<'py>,
        actions: Vec<[f32; 3]>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.step_all(py, || Ok(actions.iter().map(|&a| waypoint(a)).collect()))
    }

    fn step_discrete<'py>(
        &mut self,
        py: Python<'py>,
        actions: Vec<i64>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.step_all(py, || actions.iter().map(|&a| discrete(a)).collect())
    }

    fn step_velocity<'py>(
        &mut self,
        py: Python<'py>,
        actions: Vec<[f32; 3]>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.step_all(py, || Ok(actions.iter().map(|&a| velocity(a)).collect()))
    }
}

impl NativeVecEnv {
    /// Converts the actions and steps every env with the GIL released.
    fn step_all<'py>(
        &mut self,
        py: Python<'py>,
        actions: impl FnOnce() -> usanet::Result<Vec<Action>> + Send,
    ) -> PyResult<Bound<'py, PyAny>> {
        let n = self.env.len();
        let env = &mut self.env;
        let v = guarded(py, || env.step(&actions()?))?;
        batch(py, v, &self.spec, n)
    }
}

/// Reads an episode set (gzipped or plain JSON, Habitat's format) and returns it as JSON with
/// scene paths made absolute.
#[pyfunction]
fn read_episodes(py: Python<'_>, path: PathBuf) -> PyResult<String> {
    guarded(py, || {
        let set = EpisodeSet::read(&path)?;
        serde_json::to_string(&set).map_err(|e| {
            EnvError::EpisodeFormat {
                path: path.clone(),
                field: "<root>".into(),
                message: e.to_string(),
            }
            .into()
        })
    })
}

/// Raises a Rust panic inside a guarded call (tests that panics become exceptions).
#[pyfunction]
fn _panic_for_tests(py: Python<'_>) -> PyResult<()> {
    guarded(py, || -> usanet::Result<()> {
        panic!("deliberate test panic")
    })
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("UsanetError", py.get_type::<UsanetError>())?;
    m.add("SpecError", py.get_type::<SpecError>())?;
    m.add("SceneError", py.get_type::<SceneError>())?;
    m.add("InvalidActionError", py.get_type::<InvalidActionError>())?;
    m.add("GoalError", py.get_type::<GoalError>())?;
    m.add("ResetNeededError", py.get_type::<ResetNeededError>())?;
    m.add("InternalError", py.get_type::<InternalError>())?;
    m.add_class::<NativeEnv>()?;
    m.add_class::<NativeVecEnv>()?;
    m.add_function(wrap_pyfunction!(_panic_for_tests, m)?)?;
    m.add_function(wrap_pyfunction!(read_episodes, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
