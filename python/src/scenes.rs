//! Scenes: generated houses (`usanet.generate_scene`) and the houses of a split
//! (`usanet.split_houses`).

use std::path::PathBuf;

use pyo3::prelude::*;
use pyo3::types::PyDict;

use usanet::env::EnvSpec;

use crate::errors::guarded;
use crate::spec::apply_split;

/// A generated house (`usanet.generate_scene`): a dict of `name`, `preset`, `seed`, `rooms`
/// (`name`, `kind`, `area_m2`), `doors`, `objects` (`name`, `label`, `room`, `position`
/// `[x, y, z]` metres Z-up, `yaw` radians, `description`) and `triangles`; with `out`, also
/// written there as a Habitat scene dataset (`dataset_config`: its path).
#[pyfunction]
#[pyo3(signature = (preset, seed, out=None, force=false))]
pub(crate) fn generate_scene<'py>(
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
pub(crate) fn split_houses(
    py: Python<'_>,
    spec_path: PathBuf,
    split: String,
    count: Option<u64>,
) -> PyResult<Vec<String>> {
    guarded(py, || {
        let mut spec = EnvSpec::from_file(&spec_path)?;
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
