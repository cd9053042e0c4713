//! Conversions between Python and Rust values: observations and infos as dicts of arrays,
//! actions from Python objects (type and shape only: the values are checked in Rust), reset
//! options, the env's settings and spaces.

use std::path::{Path, PathBuf};

use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyBytes, PyDict, PyString};

use usanet::env::{
    Action, ActionMode, ActionScale, ActionValue, EnvError, EpisodeChoice, NavEnv, NavEpisode,
    Observation, ResetOptions, SpaceSpec, StepInfo,
};

use crate::errors::ErrorKind;

pub(crate) fn obs_dict<'py>(py: Python<'py>, o: Observation) -> PyResult<Bound<'py, PyDict>> {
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
pub(crate) fn geodesic_or_nan(i: &StepInfo) -> f64 {
    i.geodesic_distance_m.map_or(f64::NAN, f64::from)
}

pub(crate) fn info_dict<'py>(py: Python<'py>, i: &StepInfo) -> PyResult<Bound<'py, PyDict>> {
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
pub(crate) fn info_columns<'py>(
    py: Python<'py>,
    infos: &[StepInfo],
) -> PyResult<Bound<'py, PyDict>> {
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
pub(crate) fn expected_action(mode: ActionMode) -> &'static str {
    match mode {
        ActionMode::Discrete => "an integer index: 0 (stop), 1 (forward), 2 (left) or 3 (right)",
        ActionMode::Continuous => {
            "3 finite numbers [linear_mps, angular_radps, stop (>= 0.5 stops)]"
        }
        ActionMode::Waypoint => "3 finite numbers [x_m, y_m, stop (>= 0.5 stops)]",
    }
}

/// At most 80 characters of `obj`'s repr and its type's name, for error messages.
pub(crate) fn describe(obj: &Bound<'_, PyAny>) -> String {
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

/// The [`ActionValue`] of a Python action for an env of `mode` (`what` names it in errors):
/// an integer index for a discrete env, 3 numbers for a continuous or waypoint one. Only the
/// type and shape are converted here: [`SpaceSpec::action`] and [`NavEnv::check_action`]
/// check the values (ranges, NaN, the stop component).
pub(crate) fn action_value(
    py: Python<'_>,
    mode: ActionMode,
    action: &Bound<'_, PyAny>,
    what: &str,
) -> PyResult<ActionValue> {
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
    match mode {
        ActionMode::Discrete => {
            if action.is_instance_of::<PyBool>() {
                return Err(bad());
            }
            action.extract().map(ActionValue::Index).map_err(|_| bad())
        }
        ActionMode::Continuous | ActionMode::Waypoint => {
            if action.is_instance_of::<PyString>() || action.is_instance_of::<PyBytes>() {
                return Err(bad());
            }
            action.extract().map(ActionValue::Vector).map_err(|_| bad())
        }
    }
}

/// The physical action of `env` for `value` on `scale` ([`SpaceSpec::action`]), not yet
/// checked against the env's limits (its step does that).
pub(crate) fn action_of(
    env: &NavEnv,
    scale: ActionScale,
    value: ActionValue,
) -> Result<Action, EnvError> {
    env.space_spec(scale).action(value)
}

/// The action scale a constructor was given (`None`: physical, as the native step takes it).
pub(crate) fn scale_of(name: Option<String>, spec_path: &Path) -> Result<ActionScale, EnvError> {
    match name {
        None => Ok(ActionScale::Physical),
        Some(n) => ActionScale::from_name(&n, &spec_path.display().to_string()),
    }
}

pub(crate) fn reset_options(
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
pub(crate) fn episode_choice(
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

pub(crate) fn spec_dict<'py>(py: Python<'py>, env: &NavEnv) -> PyResult<Bound<'py, PyDict>> {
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
    d.set_item("encoder", spec.encoder.kind())?;
    d.set_item(
        "encoder_warning",
        usanet::env::encoder_warning(&spec.id, &spec.encoder),
    )?;
    Ok(d)
}

/// `space` as JSON (see `NativeEnv.space_spec`).
pub(crate) fn space_json(py: Python<'_>, space: &SpaceSpec) -> PyResult<String> {
    serde_json::to_string(space)
        .map_err(|e| ErrorKind::Internal.err(py, format!("cannot write the space spec: {e}")))
}
