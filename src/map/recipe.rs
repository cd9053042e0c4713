//! [`MapRecipe`]: the one way from a scene to a USA-Net map, used by the env's map expert,
//! the demo, `usanet train` and the eval.
//!
//! A recipe is a capture config, a map config and a text encoder. [`MapRecipe::scan`]
//! captures the scene's simulated RGB-D scan and stores it as a dataset in an
//! [`ArtefactStore`] (keyed by the scene's content and the capture config); training always
//! reads the frames back from that dataset (depth quantised to millimetres, as written), so a
//! cached and a fresh run train on the same data. [`MapRecipe::train`] trains the map on it
//! and stores the checkpoint (keyed by the capture's key, the map config and the encoder's
//! [`fingerprint`]). [`MapRecipe::build`] does both, and loads a stored map without scanning
//! at all. So one scene and one recipe give one map, whoever asks for it.

use std::sync::Arc;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::embed::{EncoderConfig, EncoderFallback, ResolvedEncoder, resolve_encoder};
use crate::math::Vec2;
use crate::physics::{PhysicsScene, RobotConfig};
use crate::progress::{Progress, Silent};
use crate::scene::Scene;
use crate::sensor::{CaptureConfig, DatasetReader, Manifest};
use crate::store::{ArtefactKey, ArtefactKind, ArtefactRecord, ArtefactStore};

use super::{CheckpointMeta, InMemoryData, MapConfig, MapError, TrainedMap, Trainer};

/// How a map is made from a scene. Defaults in brackets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct MapRecipe {
    /// The simulated scan [`CaptureConfig::default`: 240 downward frames at 160x120 with
    /// RealSense noise, every third pose also looking up].
    pub capture: CaptureConfig,
    /// The network and its training [`MapConfig::default`].
    pub map: MapConfig,
    /// The text encoder [MiniLM, fetched on first use], resolved by
    /// [`MapRecipe::encoder`]. The map's key holds its
    /// [`fingerprint`](crate::embed::fingerprint).
    pub encoder: EncoderConfig,
}

/// The scene a recipe scans and where it came from (written into the capture's manifest).
/// The scan's poses are planned collision-free for the default (Stretch) robot.
#[derive(Clone, Copy, Debug)]
pub struct ScanSubject<'a> {
    /// The scene.
    pub scene: &'a Arc<Scene>,
    /// Its file, as shown to people.
    pub source: &'a str,
    /// Its name inside a multi-scene dataset, if any.
    pub name: Option<&'a str>,
}

/// A stored scan, read back as training data.
#[derive(Debug)]
pub struct Scan {
    /// The frames as training reads them.
    pub data: InMemoryData,
    /// The true camera positions (x, y) of the scan: collision-free robot positions.
    pub poses: Vec<Vec2>,
    /// Depth points over all frames.
    pub points: usize,
    /// The stored dataset.
    pub record: ArtefactRecord,
}

/// A stored, loaded map.
pub struct BuiltMap {
    /// The map.
    pub map: TrainedMap,
    /// Its checkpoint's metadata (step, last loss).
    pub meta: CheckpointMeta,
    /// The stored checkpoint.
    pub record: ArtefactRecord,
    /// Wall time of the training, seconds, when it trained now (`None` when reused).
    pub training_seconds: Option<f64>,
}

impl std::fmt::Debug for BuiltMap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BuiltMap")
            .field("record", &self.record)
            .field("step", &self.meta.step)
            .field("training_seconds", &self.training_seconds)
            .finish()
    }
}

fn key_error(field: &'static str) -> impl FnOnce(serde_json::Error) -> MapError {
    move |e| MapError::config(field, format!("cannot be hashed into an artefact key: {e}"))
}

impl MapRecipe {
    /// The key of the scan of `scene` under this recipe.
    ///
    /// # Errors
    /// [`MapError::InvalidConfig`] when the capture config cannot be serialised.
    pub fn scan_key(&self, scene: &Scene) -> Result<ArtefactKey, MapError> {
        scene
            .content_key()
            .derive("capture", &self.capture)
            .map_err(key_error("capture"))
    }

    /// The recipe's text encoder ([`resolve_encoder`], no fallback): the instance every user
    /// of this config in the process shares.
    ///
    /// # Errors
    /// The encoder's loading or fetching error.
    pub fn encoder(&self) -> Result<ResolvedEncoder, MapError> {
        Ok(resolve_encoder(
            &self.encoder,
            EncoderFallback::Fail,
            &mut |note| log::info!("{note}"),
        )?)
    }

    /// The key of the map trained from the scan `scan_key` with the recipe's encoder.
    ///
    /// # Errors
    /// The encoder's errors; [`MapError::InvalidConfig`] when the map config cannot be
    /// serialised.
    pub fn map_key(&self, scan_key: &ArtefactKey) -> Result<ArtefactKey, MapError> {
        let print = self.encoder()?.summary.fingerprint;
        scan_key
            .derive("map", &(&self.map, &print))
            .map_err(key_error("map"))
    }

    /// The scan of `subject`: read from `store` when stored, else captured (frames counted on
    /// `progress`), written as a dataset and published, then read back.
    ///
    /// # Errors
    /// Capture, dataset and store errors.
    pub fn scan(
        &self,
        subject: ScanSubject<'_>,
        store: &ArtefactStore,
        progress: &dyn Progress,
    ) -> Result<Scan, MapError> {
        let key = self.scan_key(subject.scene)?;
        let record = store.get_or_make(ArtefactKind::Capture, &key, |tmp| {
            let physics = PhysicsScene::new(subject.scene, RobotConfig::default())?;
            progress.set_total(self.capture.total_frames() as u64);
            let frames =
                crate::sensor::capture(subject.scene.clone(), &physics, &self.capture, progress)?;
            let manifest = Manifest::for_capture(
                subject.source.to_string(),
                subject.name.map(String::from),
                subject.scene,
                &self.capture,
                frames.len(),
            );
            progress.status("writing");
            crate::sensor::write_dataset(tmp, &manifest, &frames, false, &Silent)?;
            Ok::<(), MapError>(())
        })?;
        progress.status("reading back");
        read_scan(record, subject.source)
    }

    /// The map trained on `scan` with the recipe's encoder: loaded from `store` when stored,
    /// else trained (`map.steps` steps on `progress`) and published.
    ///
    /// # Errors
    /// Encoder, training, checkpoint and store errors.
    pub fn train(
        &self,
        scan: &Scan,
        store: &ArtefactStore,
        progress: &dyn Progress,
    ) -> Result<BuiltMap, MapError> {
        let encoder = self.encoder()?.embedder;
        let key = self.map_key(&scan.record.key)?;
        let mut seconds = None;
        let record = store.get_or_make(ArtefactKind::Map, &key, |tmp| {
            let t = Instant::now();
            let mut trainer = Trainer::new(self.map.clone(), &scan.data, encoder.as_ref())?;
            trainer.train(&scan.data, self.map.steps as u64, progress, Some(tmp))?;
            seconds = Some(t.elapsed().as_secs_f64());
            Ok::<(), MapError>(())
        })?;
        load(record, encoder, seconds)
    }

    /// The map of `subject`: loaded from `store` when stored (no scan is read), else
    /// [`MapRecipe::scan`] then [`MapRecipe::train`].
    ///
    /// # Errors
    /// As [`MapRecipe::scan`] and [`MapRecipe::train`].
    pub fn build(
        &self,
        subject: ScanSubject<'_>,
        store: &ArtefactStore,
        progress: &dyn Progress,
    ) -> Result<BuiltMap, MapError> {
        let key = self.map_key(&self.scan_key(subject.scene)?)?;
        if let Some(dir) = store.lookup(ArtefactKind::Map, &key) {
            let record = ArtefactRecord {
                key,
                dir,
                reused: true,
            };
            return load(record, self.encoder()?.embedder, None);
        }
        let scan = self.scan(subject, store, progress)?;
        self.train(&scan, store, progress)
    }
}

fn load(
    record: ArtefactRecord,
    encoder: Arc<dyn crate::embed::Embedder>,
    training_seconds: Option<f64>,
) -> Result<BuiltMap, MapError> {
    let meta = CheckpointMeta::load(&record.dir)?;
    let map = TrainedMap::load(&record.dir, Box::new(encoder))?;
    Ok(BuiltMap {
        map,
        meta,
        record,
        training_seconds,
    })
}

/// A stored capture dataset as training data, with its true camera positions.
fn read_scan(record: ArtefactRecord, source: &str) -> Result<Scan, MapError> {
    let reader = DatasetReader::open(&record.dir)?;
    let data = InMemoryData::from_reader(&reader, source.to_string())?;
    let poses = reader
        .records
        .iter()
        .map(|r| {
            let rows = r.world_from_camera_true.unwrap_or(r.world_from_camera);
            Vec2::new(rows[0][3], rows[1][3])
        })
        .collect();
    let points = data.frames.iter().map(|f| f.points.len()).sum();
    Ok(Scan {
        data,
        poses,
        points,
        record,
    })
}
