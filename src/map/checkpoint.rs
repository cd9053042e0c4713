//! Checkpoints: a folder holding the burn records of the network and the optimizer plus a
//! JSON file with the config, the step and the data reference. Written atomically: into a
//! sibling temporary folder, then swapped in by renames.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{MapConfig, MapError, ObjectInfo};
use crate::store::{OnExisting, publish_dir};

/// File of the checkpoint's metadata ([`CheckpointMeta`], JSON).
pub const CHECKPOINT_META: &str = "map.json";
/// File of the network weights (burnpack).
pub const CHECKPOINT_WEIGHTS: &str = "weights.bpk";
/// File of the optimizer state (burnpack).
pub const CHECKPOINT_OPTIM: &str = "optimizer.bpk";
/// File of the hash-grid tables' Adam moments (burnpack; hash-grid maps only, which train
/// their tables outside burn's optimizer).
pub const CHECKPOINT_GRID_OPTIM: &str = "grid_optimizer.bpk";

/// One object of the training data, as stored.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StoredObject {
    /// Instance id.
    pub instance_id: u32,
    /// Label.
    pub label: String,
    /// Description.
    pub description: Option<String>,
    /// The target embedding given with the data (user features), when there was one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub feature: Option<Vec<f32>>,
}

/// What a checkpoint says besides its weights.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheckpointMeta {
    /// The training config.
    pub config: MapConfig,
    /// Steps done.
    pub step: u64,
    /// The scene or dataset trained from.
    pub source: String,
    /// Noise preset or description of the capture, when known.
    pub noise: Option<crate::sensor::NoiseConfig>,
    /// The objects of the training data.
    pub objects: Vec<StoredObject>,
    /// Last loss seen.
    pub last_loss: Option<f32>,
    /// The noise and density the `estimated` bias correction measured on the training data
    /// (absent in checkpoints from before the measurement, which used the fixed estimate).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bias_estimate: Option<crate::sensor::SurfaceCloudBias>,
}

impl CheckpointMeta {
    pub(crate) fn objects_info(&self) -> Vec<ObjectInfo> {
        self.objects
            .iter()
            .map(|o| ObjectInfo {
                instance_id: o.instance_id,
                label: o.label.clone(),
                description: o.description.clone(),
                feature: o.feature.clone(),
            })
            .collect()
    }

    /// Reads `dir/map.json`.
    ///
    /// # Errors
    /// [`MapError::Io`] / [`MapError::Json`] naming the file.
    pub fn load(dir: &Path) -> Result<Self, MapError> {
        let path = dir.join(CHECKPOINT_META);
        let text = std::fs::read_to_string(&path).map_err(|source| MapError::Io {
            path: path.clone(),
            source,
        })?;
        let meta: Self = serde_json::from_str(&text).map_err(|e| MapError::Json {
            path: path.clone(),
            message: e.to_string(),
        })?;
        meta.config.validate()?;
        Ok(meta)
    }
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> MapError + '_ {
    move |source| MapError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Writes a checkpoint folder atomically: `write` fills a fresh temporary folder next to
/// `dir`, which then replaces `dir` (the old one is moved aside and removed after the swap).
pub(crate) fn write_atomically(
    dir: &Path,
    write: impl FnOnce(&Path) -> Result<(), MapError>,
) -> Result<(), MapError> {
    publish_dir(dir, OnExisting::Replace, write).map(|_| ())
}

/// Writes `meta` as JSON to `dir/map.json`.
pub(crate) fn write_meta(dir: &Path, meta: &CheckpointMeta) -> Result<(), MapError> {
    let path = dir.join(CHECKPOINT_META);
    let text = serde_json::to_string_pretty(meta).map_err(|e| MapError::Json {
        path: path.clone(),
        message: e.to_string(),
    })?;
    std::fs::write(&path, text).map_err(io(&path))
}
