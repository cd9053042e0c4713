//! [`load_scene`]: one entry point for every supported scene format.

use std::path::Path;

use super::error::SceneError;
use super::gltf_loader::load_gltf_scene;
use super::habitat::{load_habitat_asset_config, load_habitat_dataset, load_habitat_instance};
use super::model::Scene;

/// Loads a scene from any supported file:
/// - a `.glb` / `.gltf` file (Y-up, converted to Z-up);
/// - a `*.stage_config.json` / `*.object_config.json` (one asset with its `up`/`front` and
///   scale applied);
/// - a `*.scene_instance.json` (its dataset config is found by walking up the folders);
/// - a `*.scene_dataset_config.json` with `scene_name` (the name of one of its scene instances;
///   when `None` and the dataset has exactly one scene, that one).
///
/// # Errors
/// [`SceneError::UnsupportedFormat`] for other files; any loader error otherwise.
pub fn load_scene(path: &Path, scene_name: Option<&str>) -> Result<Scene, SceneError> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_lowercase())
        .unwrap_or_default();
    if !path.exists() {
        return Err(SceneError::io(
            path,
            std::io::Error::new(std::io::ErrorKind::NotFound, "file does not exist"),
        ));
    }
    if name.ends_with(".glb") || name.ends_with(".gltf") {
        load_gltf_scene(path)
    } else if name.ends_with(".stage_config.json") || name.ends_with(".object_config.json") {
        load_habitat_asset_config(path)
    } else if name.ends_with(".scene_instance.json") {
        load_habitat_instance(path)
    } else if name.ends_with(".scene_dataset_config.json") {
        match scene_name {
            Some(n) => load_habitat_dataset(path, n),
            None => {
                let names = super::habitat::scene_names(path)?;
                match names.as_slice() {
                    [only] => load_habitat_dataset(path, only),
                    _ => Err(SceneError::MissingReference {
                        path: path.to_path_buf(),
                        what: "scene name (pass one)".into(),
                        reference: String::new(),
                        hint: format!("; scenes in this dataset: {}", names.join(", ")),
                    }),
                }
            }
        }
    } else {
        Err(SceneError::UnsupportedFormat {
            path: path.to_path_buf(),
        })
    }
}
