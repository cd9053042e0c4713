//! Habitat scene datasets (the format ReplicaCAD uses).
//!
//! Entry points: [`load_habitat_dataset`] (a `*.scene_dataset_config.json` and a scene name) and
//! [`load_habitat_instance`] (a `*.scene_instance.json`; its dataset is found above it).
//! Habitat's world is Y-up with -Z forward; scenes are converted to usanet's Z-up frame.

mod dataset;
mod json;
mod loader;
mod urdf;

pub use self::loader::{
    find_dataset_config, load_habitat_asset_config, load_habitat_dataset, load_habitat_instance,
    scene_names,
};
