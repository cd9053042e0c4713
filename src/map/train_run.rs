//! [`MapRecipe::train_run`]: a training run into a map folder, as `usanet train` does it —
//! from a scene (the recipe's stored scan) or a captured dataset, resumed from the folder's
//! checkpoint or fresh, with a time limit, on a device, with frames held out — and, when the run
//! is the recipe's map (a scene, trained in one go on the CPU), stored where the env's map
//! expert and the demo find it.

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::progress::Progress;
use crate::sensor::{DATASET_MANIFEST, DatasetReader};
use crate::store::{ArtefactKey, ArtefactKind, ArtefactStore};

use super::recipe::{MapRecipe, ScanSubject};
use super::{CHECKPOINT_META, InMemoryData, MapDevice, MapError, Trainer};

/// The file of a map folder listing the dataset frames held out of its training.
pub const HELD_OUT_FILE: &str = "held_out.json";

/// What a run trains from.
#[derive(Clone, Copy, Debug)]
pub enum TrainingSource<'a> {
    /// A scene, scanned by the recipe's capture (the stored scan when there is one).
    Scene(ScanSubject<'a>),
    /// A dataset folder written by `usanet capture` or an importer: its frames as they are.
    Dataset(&'a Path),
}

impl TrainingSource<'_> {
    /// A dataset when `path` holds a dataset manifest, else `None`.
    pub fn dataset(path: &Path) -> Option<TrainingSource<'_>> {
        path.join(DATASET_MANIFEST)
            .is_file()
            .then_some(TrainingSource::Dataset(path))
    }
}

/// How a run trains; none of it is part of the map's key. Defaults in brackets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainRunOptions {
    /// Continue from the checkpoint in the map folder when there is one [true].
    pub resume: bool,
    /// Stop after this many seconds of training (wall time; the checkpoint is written) [none].
    pub time_limit_s: Option<f64>,
    /// Where training runs [cpu].
    pub device: MapDevice,
    /// Datasets only: leave every K-th frame (K-1, 2K-1, ...) out of training and list them in
    /// the map folder's [`HELD_OUT_FILE`], K >= 2 [none].
    pub hold_out_every: Option<usize>,
}

impl Default for TrainRunOptions {
    fn default() -> Self {
        Self {
            resume: true,
            time_limit_s: None,
            device: MapDevice::Cpu,
            hold_out_every: None,
        }
    }
}

/// What a run did.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainRunReport {
    /// The map folder.
    pub out: PathBuf,
    /// Where the map was stored in the artefact store, when the run was the recipe's map.
    pub stored: Option<PathBuf>,
    /// The step the run started from (0 unless resumed).
    pub start_step: u64,
    /// The step it reached.
    pub steps: u64,
    /// Wall time of the training, seconds.
    pub seconds: f64,
    /// The loss of the last step, when a step ran.
    pub final_loss: Option<f32>,
    /// Frames trained on.
    pub frames: usize,
    /// Frames held out.
    pub held_out: usize,
}

impl TrainRunReport {
    /// Training steps per second of this run.
    pub fn steps_per_s(&self) -> f64 {
        (self.steps - self.start_step) as f64 / self.seconds.max(1e-9)
    }
}

impl MapRecipe {
    /// The frames `source` gives under this recipe (a scene's stored or new scan, with its key;
    /// a dataset's frames as they are), with notes on `progress` about what was read.
    ///
    /// # Errors
    /// Scan and dataset errors.
    pub fn training_data(
        &self,
        source: TrainingSource<'_>,
        store: &ArtefactStore,
        progress: &dyn Progress,
    ) -> Result<(InMemoryData, Option<ArtefactKey>), MapError> {
        match source {
            TrainingSource::Scene(subject) => {
                let scan = self.scan(subject, store, progress)?;
                progress.note(&format!(
                    "{} {} frames ({})",
                    if scan.record.reused {
                        "read the stored scan of"
                    } else {
                        "captured"
                    },
                    scan.data.frames.len(),
                    scan.record.dir.display()
                ));
                Ok((scan.data, Some(scan.record.key)))
            }
            TrainingSource::Dataset(path) => Ok((read_dataset(path, progress)?, None)),
        }
    }

    /// Trains the recipe's map into `out` from `source` (see the module docs), telling
    /// `progress` how it goes and noting what a user should know (frames read, a dataset
    /// without labels, a resumed run, where the map was stored).
    ///
    /// # Errors
    /// [`MapError::InvalidConfig`] for a hold-out below 2 or on a scene; scan, dataset,
    /// encoder, training, checkpoint and store errors.
    pub fn train_run(
        &self,
        source: TrainingSource<'_>,
        out: &Path,
        store: &ArtefactStore,
        options: &TrainRunOptions,
        progress: &dyn Progress,
    ) -> Result<TrainRunReport, MapError> {
        let (mut data, scan_key) = self.training_data(source, store, progress)?;
        let held_out = match (options.hold_out_every, source) {
            (None, _) => Vec::new(),
            (Some(k), _) if k < 2 => {
                return Err(MapError::config(
                    "hold_out_every",
                    format!("{k}: expected at least 2"),
                ));
            }
            (Some(_), TrainingSource::Scene(_)) => {
                return Err(MapError::config(
                    "hold_out_every",
                    "needs a dataset folder to train from (a scene's scan is the recipe's)",
                ));
            }
            (Some(k), TrainingSource::Dataset(_)) => hold_out(&mut data, k),
        };
        if !held_out.is_empty() {
            progress.note(&format!(
                "holding out {} frames for evaluation",
                held_out.len()
            ));
        }
        let encoder = self.encoder()?.embedder;
        let resumed = options.resume && out.join(CHECKPOINT_META).exists();
        let mut trainer = if resumed {
            let t = Trainer::resume_on(out, &data, encoder.as_ref(), options.device)?;
            progress.note(&format!(
                "resuming {} at step {}",
                out.display(),
                t.step_count()
            ));
            t
        } else {
            Trainer::new_on(self.map.clone(), &data, encoder.as_ref(), options.device)?
        };
        let steps = self.map.steps as u64;
        let start_step = trainer.step_count();
        let t = Instant::now();
        let stats = trainer.train_for(&data, steps, options.time_limit_s, progress, Some(out))?;
        let seconds = t.elapsed().as_secs_f64();
        if let TrainingSource::Dataset(path) = source
            && !held_out.is_empty()
        {
            let file = out.join(HELD_OUT_FILE);
            let json =
                serde_json::json!({"dataset": path.display().to_string(), "frames": held_out});
            crate::store::write_file(&file, json.to_string().as_bytes())?;
        }
        // A scene's map trained in one go on the CPU is the recipe's map.
        let stored = match scan_key {
            Some(scan_key)
                if !resumed
                    && options.device == MapDevice::Cpu
                    && trainer.step_count() == steps =>
            {
                let record = store.import(ArtefactKind::Map, &self.map_key(&scan_key)?, out)?;
                progress.note(&format!("stored as {}", record.dir.display()));
                Some(record.dir)
            }
            _ => None,
        };
        Ok(TrainRunReport {
            out: out.to_path_buf(),
            stored,
            start_step,
            steps: trainer.step_count(),
            seconds,
            final_loss: stats.last().map(|s| s.loss),
            frames: data.frames.len(),
            held_out: held_out.len(),
        })
    }
}

/// The frames of the dataset at `path`, with notes on what it lacks.
fn read_dataset(path: &Path, progress: &dyn Progress) -> Result<InMemoryData, MapError> {
    let reader = DatasetReader::open(path)?;
    let data = InMemoryData::from_reader(&reader, path.display().to_string())?;
    progress.note(&format!(
        "read {} frames from the dataset {}",
        data.frames.len(),
        path.display()
    ));
    if data.objects.is_empty() {
        progress.note(
            "no labelled objects (geometry only): the semantic head trains on nothing, so text \
             queries on this map mean nothing",
        );
    }
    if let (None, Some(n)) = (reader.manifest.noise, data.noise) {
        progress.note(&format!(
            "no noise model (a real scan): point scatter {:.3} m estimated from the data",
            n.depth.sigma0_m
        ));
    }
    Ok(data)
}

/// Removes every `k`-th frame (k-1, 2k-1, ...) from `data` and returns their indices.
fn hold_out(data: &mut InMemoryData, k: usize) -> Vec<usize> {
    let held: Vec<usize> = (0..data.frames.len()).filter(|i| i % k == k - 1).collect();
    let mut i = 0;
    data.frames.retain(|_| {
        i += 1;
        (i - 1) % k != k - 1
    });
    held
}
