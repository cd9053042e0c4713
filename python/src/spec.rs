//! Spec and episode files: the constructors' spec with its overrides ([`load_spec`]), and the
//! lookup functions the Python package finds specs with (`EnvSpec::locate`, the CLI's rule).

use std::path::PathBuf;

use pyo3::prelude::*;

use usanet::env::{EnvError, EnvSpec, EpisodeSet, HouseSplit, encoder_from_name};
use usanet::eval::PhrasingSet;

use crate::errors::guarded;

/// The constructor's overrides of the spec's stopping rule (`task.stop_hold_steps`,
/// `task.success_on_arrival`).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct StopOverrides {
    /// `task.stop_hold_steps`.
    pub(crate) hold_steps: Option<u32>,
    /// `task.success_on_arrival`.
    pub(crate) on_arrival: Option<bool>,
}

/// The constructor's `split` (`"train"`, `"val"`, `"test"`) of a `[scene.houses]` spec.
pub(crate) fn apply_split(spec: &mut EnvSpec, split: Option<String>) -> Result<(), EnvError> {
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
pub(crate) fn load_spec(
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
    let mut spec = EnvSpec::from_file(&spec_path)?;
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

/// Reads an episode set (gzipped or plain JSON, Habitat's format) and returns it as JSON with
/// scene paths made absolute.
#[pyfunction]
pub(crate) fn read_episodes(py: Python<'_>, path: PathBuf) -> PyResult<String> {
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
pub(crate) fn read_spec_header(py: Python<'_>, path: PathBuf) -> PyResult<(String, u32)> {
    guarded(py, || {
        let spec = EnvSpec::from_file(&path)?;
        Ok((spec.id, spec.max_episode_steps))
    })
}

/// The folders an env id is looked up in, `$USANET_ENVS_DIR`'s then `shipped`
/// ([`EnvSpec::search_dirs`], the CLI's rule).
#[pyfunction]
pub(crate) fn spec_search_dirs(shipped: PathBuf) -> Vec<PathBuf> {
    EnvSpec::search_dirs(&shipped)
}

/// The spec file of `id_or_path` (a `.toml` path, or an id looked up in
/// [`spec_search_dirs`]): [`EnvSpec::locate`], the CLI's rule; `SpecError` naming the folders
/// and the known ids otherwise.
#[pyfunction]
pub(crate) fn locate_spec(
    py: Python<'_>,
    id_or_path: String,
    shipped: PathBuf,
) -> PyResult<PathBuf> {
    guarded(py, || {
        EnvSpec::locate(&id_or_path, &EnvSpec::search_dirs(&shipped))
    })
}
