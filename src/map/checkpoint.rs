//! Checkpoints: a folder holding the burn records of the network and the optimizer plus a
//! JSON file with the config, the step and the data reference. Written atomically: into a
//! sibling temporary folder, then swapped in by renames.

use std::path::Path;

use burn::module::{Module, Param};
use burn::tensor::{Device, Tensor, TensorData};
use serde::{Deserialize, Serialize};

use super::{MapConfig, MapError, ObjectInfo};
use crate::store::{OnExisting, publish_dir};

/// File of the checkpoint's metadata ([`CheckpointMeta`], JSON).
pub const CHECKPOINT_META: &str = "map.json";
/// File of the network weights (burnpack).
pub const CHECKPOINT_WEIGHTS: &str = "weights.bpk";
/// File of the optimizer state (burnpack).
pub const CHECKPOINT_OPTIM: &str = "optimizer.bpk";
/// File of the Adam moments of what trains outside burn's optimizer (burnpack): the network
/// when trained on the CPU, then the hash-grid tables.
pub const CHECKPOINT_MOMENTS: &str = "moments.bpk";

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

/// One tensor's Adam moments (first, second).
pub(super) type MomentPair = (Vec<f32>, Vec<f32>);

/// Adam's (first, second) moments of a list of tensors, as [`CHECKPOINT_MOMENTS`] holds them.
#[derive(Module, Debug)]
struct Moments {
    first: Vec<Param<Tensor<1>>>,
    second: Vec<Param<Tensor<1>>>,
}

impl Moments {
    fn of(pairs: &[(&[f32], &[f32])], device: &Device) -> Self {
        let t = |v: &[f32]| {
            Param::from_tensor(Tensor::<1>::from_data(
                TensorData::new(v.to_vec(), [v.len()]),
                device,
            ))
        };
        Self {
            first: pairs.iter().map(|p| t(p.0)).collect(),
            second: pairs.iter().map(|p| t(p.1)).collect(),
        }
    }
}

/// Writes the moments `pairs` (first, second) to `path`.
pub(super) fn save_moments(
    path: &Path,
    pairs: &[(&[f32], &[f32])],
    device: &Device,
) -> Result<(), MapError> {
    Moments::of(pairs, device)
        .save_file(path)
        .map_err(|e| MapError::Record {
            path: path.to_path_buf(),
            message: format!("{e:?}"),
        })
}

/// Reads moments of tensors of `lengths` values from `path`.
pub(super) fn load_moments(
    path: &Path,
    lengths: &[usize],
    device: &Device,
) -> Result<Vec<MomentPair>, MapError> {
    let record = |message: String| MapError::Record {
        path: path.to_path_buf(),
        message,
    };
    if !path.exists() {
        return Err(record(
            "missing: the checkpoint was written by burn's optimizer (a GPU run or an older \
             usanet); resume it with the device it was trained on, or retrain with --fresh"
                .into(),
        ));
    }
    let zeros: Vec<Vec<f32>> = lengths.iter().map(|&n| vec![0.0; n]).collect();
    let pairs: Vec<(&[f32], &[f32])> = zeros.iter().map(|z| (&z[..], &z[..])).collect();
    let loaded = Moments::of(&pairs, device)
        .try_load_file(path)
        .map_err(|e| record(format!("{e:?}")))?;
    let read = |p: &Param<Tensor<1>>| {
        p.val()
            .into_data()
            .try_into_vec_as::<f32>()
            .map_err(|e| record(format!("{e:?}")))
    };
    let mut out = Vec::with_capacity(lengths.len());
    for ((a, b), &n) in loaded.first.iter().zip(&loaded.second).zip(lengths) {
        let (a, b) = (read(a)?, read(b)?);
        if a.len() != n || b.len() != n {
            return Err(record(format!(
                "a moment of {} values where {n} were expected",
                a.len()
            )));
        }
        out.push((a, b));
    }
    if out.len() != lengths.len() {
        return Err(record(format!(
            "{} moment pairs where {} were expected",
            out.len(),
            lengths.len()
        )));
    }
    Ok(out)
}
