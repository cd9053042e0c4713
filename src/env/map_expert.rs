//! The map-based expert: the USA-Net map of the env's scene, made by the [`MapRecipe`] of the
//! spec's `[expert]` table (a simulated scan, then training) once per (scene content, recipe,
//! encoder) and kept in the [`ArtefactStore`] (`~/.cache/usanet/store/`) that the demo and
//! `usanet train` share: the same scene and recipe give the same map whichever made it.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::error::Result;
use crate::embed::EncoderConfig;
use crate::map::{MapConfig, MapRecipe, ScanSubject, TrainedMap};
use crate::scene::Scene;
use crate::sensor::CaptureConfig;
use crate::store::ArtefactStore;

use super::error::EnvError;

/// The planner the expert follows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ExpertSource {
    /// A grid over the exact scene field (an oracle).
    GroundTruth,
    /// A grid over the USA-Net map of the scene (trained on the expert's first use from a
    /// simulated scan, cached) [default: what a robot has].
    #[default]
    Map,
}

/// The expert: its source and, for `map`, how the map is captured and trained. Defaults in
/// brackets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExpertSpec {
    /// `map` or `ground_truth` (the oracle) [map].
    pub source: ExpertSource,
    /// The scan the map is trained on, `[expert.capture]` [`CaptureConfig::default`, as
    /// `usanet train` and the demo: 240 downward frames at 160x120 with RealSense noise, every
    /// third pose also looking up].
    pub capture: CaptureConfig,
    /// The map's training config [`MapConfig::default`] (3000 steps).
    pub map: MapConfig,
    /// The artefact store's folder, shared with the demo's `--cache` and `usanet train
    /// --cache` [`$XDG_CACHE_HOME/usanet/store` or `~/.cache/usanet/store`].
    pub cache_dir: Option<PathBuf>,
    /// A map folder of this scene written by `usanet train` (or the demo) to plan on instead
    /// of training one; relative to the spec file's directory. The capture and map tables
    /// above are then unused [none].
    pub map_dir: Option<PathBuf>,
}

impl Default for ExpertSpec {
    fn default() -> Self {
        Self {
            source: ExpertSource::Map,
            capture: CaptureConfig::default(),
            map: MapConfig::default(),
            cache_dir: None,
            map_dir: None,
        }
    }
}

impl ExpertSpec {
    /// The recipe of the expert's map with the env's `encoder`.
    pub fn recipe(&self, encoder: &EncoderConfig) -> MapRecipe {
        MapRecipe {
            capture: self.capture.clone(),
            map: self.map.clone(),
            encoder: encoder.clone(),
        }
    }

    /// The artefact store the map is kept in: `cache_dir`, else the default one.
    ///
    /// # Errors
    /// [`EnvError::MapCache`] when no `cache_dir` is set and neither `$XDG_CACHE_HOME` nor
    /// `$HOME` is.
    pub fn store(&self) -> Result<ArtefactStore, EnvError> {
        let root = match &self.cache_dir {
            Some(d) => d.clone(),
            None => ArtefactStore::default_root().ok_or_else(|| EnvError::MapCache {
                path: PathBuf::from("~/.cache/usanet/store"),
                message: "neither XDG_CACHE_HOME nor HOME is set: set `expert.cache_dir`".into(),
            })?,
        };
        Ok(ArtefactStore::at(root))
    }
}

/// Where a map came from.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct MapCacheEntry {
    /// The cache key (hex).
    pub key: String,
    /// The map's folder (a [`Trainer::save`] checkpoint).
    pub dir: PathBuf,
    /// Whether the entry was already there (no training happened).
    pub reused: bool,
}

/// The map of `scene` for `spec`: the spec's `map_dir` when it names one (its key is
/// `"map_dir"`), else [`MapRecipe::build`] of the spec's recipe in its store (loaded when
/// stored, else scanned and trained, plain progress lines on a terminal).
///
/// # Errors
/// Capture, training, store and load errors; [`EnvError::MapCache`].
pub fn cached_map(
    scene: &Arc<Scene>,
    spec: &ExpertSpec,
    encoder: &EncoderConfig,
) -> Result<(TrainedMap, MapCacheEntry)> {
    let recipe = spec.recipe(encoder);
    if let Some(dir) = &spec.map_dir {
        let map = TrainedMap::load(dir, Box::new(recipe.encoder()?.embedder))?;
        let entry = MapCacheEntry {
            key: "map_dir".into(),
            dir: dir.clone(),
            reused: true,
        };
        return Ok((map, entry));
    }
    let store = spec.store()?;
    let source = scene.source.as_ref().map_or_else(
        || "the env's scene".to_string(),
        |p| p.display().to_string(),
    );
    // Minutes of work on an env's first use: plain lines on a terminal (no bar: the library
    // draws none).
    let progress: &dyn crate::progress::Progress = if std::io::stderr().is_terminal() {
        &crate::progress::LogLines::default()
    } else {
        &crate::progress::Silent
    };
    let built = recipe.build(
        ScanSubject {
            scene,
            source: &source,
            name: None,
        },
        &store,
        progress,
    )?;
    let entry = MapCacheEntry {
        key: built.record.key.short().to_string(),
        dir: built.record.dir,
        reused: built.record.reused,
    };
    Ok((built.map, entry))
}
