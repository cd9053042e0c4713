//! [`TrainingData`]: posed RGB-D frames with instance labels, the input of training.
//! [`InMemoryData`] renders them from a scene ([`InMemoryData::capture`]) or reads a dataset
//! written by `usanet capture` ([`InMemoryData::from_dataset`]).

use std::path::Path;
use std::sync::Arc;

use crate::math::{Affine3A, Vec3};
use crate::physics::{PhysicsScene, RobotConfig};
use crate::scene::Scene;
use crate::sensor::{
    CaptureConfig, DatasetReader, Frame, ImportRecord, Intrinsics, NoiseConfig, capture,
};

use super::MapError;

/// What the semantic target of an object is made from.
#[derive(Clone, Debug, PartialEq)]
pub struct ObjectInfo {
    /// `SceneObject::instance_id` (>= 1).
    pub instance_id: u32,
    /// Class label ("sofa").
    pub label: String,
    /// Free-text description, when the scene has one.
    pub description: Option<String>,
    /// A target embedding given with the data (user features of an imported scan); when
    /// present, training uses it instead of embedding the texts. Length: the map's
    /// `embedding_dim`.
    pub feature: Option<Vec<f32>>,
}

impl From<&crate::scene::SceneObject> for ObjectInfo {
    fn from(o: &crate::scene::SceneObject) -> Self {
        Self {
            instance_id: o.instance_id,
            label: o.label.clone(),
            description: o.description.clone(),
            feature: None,
        }
    }
}

impl From<&crate::sensor::ObjectEntry> for ObjectInfo {
    fn from(o: &crate::sensor::ObjectEntry) -> Self {
        Self {
            instance_id: o.instance_id,
            label: o.label.clone(),
            description: o.description.clone(),
            feature: o.feature.clone(),
        }
    }
}

impl ObjectInfo {
    /// The text that is embedded as this object's semantic target: the description when
    /// present, else the label.
    pub fn text(&self) -> &str {
        self.description.as_deref().unwrap_or(&self.label)
    }
}

/// One frame ready for sampling: camera origin and the world points of its valid pixels.
#[derive(Clone, Debug, PartialEq)]
pub struct PreparedFrame {
    /// Reported camera position (world).
    pub origin: Vec3,
    /// World points of every valid pixel (back-projected with the reported pose).
    pub points: Vec<Vec3>,
    /// Instance id of each point.
    pub instance_ids: Vec<u32>,
}

impl PreparedFrame {
    /// Back-projects `frame` seen with `intrinsics` from `world_from_camera` (the reported
    /// pose); invalid pixels are skipped.
    pub fn from_frame(
        frame: &Frame,
        intrinsics: &Intrinsics,
        world_from_camera: &Affine3A,
    ) -> Self {
        let mut points = Vec::new();
        let mut instance_ids = Vec::new();
        for v in 0..frame.height {
            for u in 0..frame.width {
                let i = frame.index(u, v);
                let d = frame.depth_m[i];
                if d > 0.0 {
                    points.push(world_from_camera.transform_point3(intrinsics.unproject(u, v, d)));
                    instance_ids.push(frame.instance_id[i]);
                }
            }
        }
        Self {
            origin: world_from_camera.translation.into(),
            points,
            instance_ids,
        }
    }
}

/// Posed frames with labels: what a map is trained from.
pub trait TrainingData: Sync {
    /// Number of frames.
    fn frame_count(&self) -> usize;
    /// Frame `i` (`i < frame_count()`).
    fn frame(&self, i: usize) -> &PreparedFrame;
    /// The objects the instance ids refer to.
    fn objects(&self) -> &[ObjectInfo];
    /// The noise the frames were captured with, when known (used by the bias estimate).
    fn noise(&self) -> Option<&NoiseConfig>;
    /// A reference to where the data came from (scene or dataset path), stored in checkpoints.
    fn source(&self) -> &str;
}

/// Frames held in memory.
#[derive(Clone, Debug)]
pub struct InMemoryData {
    /// The frames.
    pub frames: Vec<PreparedFrame>,
    /// The objects.
    pub objects: Vec<ObjectInfo>,
    /// The capture noise.
    pub noise: Option<NoiseConfig>,
    /// Source reference.
    pub source: String,
}

impl InMemoryData {
    /// Renders a scan of `scene` with [`capture`](crate::sensor::capture): the robot drives
    /// a scan trajectory, the Stretch head camera renders `config.total_frames()` frames
    /// (the downward view and the look-up frames), and `config.noise` corrupts depth and
    /// reports a noisy pose; points are back-projected with the reported pose.
    ///
    /// # Errors
    /// When the physics world cannot be built, the scan cannot be planned or a capture
    /// parameter is invalid.
    pub fn capture(
        scene: Arc<Scene>,
        source: impl Into<String>,
        config: &CaptureConfig,
        progress: &dyn crate::progress::Progress,
    ) -> Result<Self, MapError> {
        let physics = PhysicsScene::new(&scene, RobotConfig::default())?;
        let objects = scene.objects.iter().map(ObjectInfo::from).collect();
        let intrinsics = config.intrinsics();
        let frames = capture(scene, &physics, config, progress)?
            .iter()
            .map(|f| PreparedFrame::from_frame(&f.frame, &intrinsics, &f.world_from_camera))
            .collect();
        Ok(Self {
            frames,
            objects,
            noise: Some(config.noise),
            source: source.into(),
        })
    }
}

impl InMemoryData {
    /// Reads every frame of a dataset written by `usanet capture` /
    /// [`write_dataset`](crate::sensor::write_dataset) or `usanet import`: the reported (noisy)
    /// poses (true poses are never read), the manifest's objects and noise model; `source`
    /// names the dataset in checkpoints. An imported scan has no noise model: its point
    /// scatter is estimated from the data ([`noise_estimated_from_import`]), which the
    /// `estimated` bias correction and the observed space use.
    ///
    /// # Errors
    /// [`MapError::Dataset`] naming the file that is missing or malformed, or
    /// [`MapError::Data`] when the dataset has no frames.
    pub fn from_dataset(dir: &Path) -> Result<Self, MapError> {
        Self::from_reader(&DatasetReader::open(dir)?, dir.display().to_string())
    }

    /// As [`InMemoryData::from_dataset`] for an already opened dataset.
    ///
    /// # Errors
    /// As [`InMemoryData::from_dataset`].
    pub fn from_reader(reader: &DatasetReader, source: String) -> Result<Self, MapError> {
        if reader.is_empty() {
            return Err(MapError::Data {
                message: format!("{source}: the dataset has no frames"),
            });
        }
        let mut frames = Vec::with_capacity(reader.len());
        for (i, record) in reader.records.iter().enumerate() {
            let f = reader.frame(i)?;
            frames.push(PreparedFrame::from_frame(
                &f.frame,
                &record.intrinsics,
                &f.world_from_camera,
            ));
        }
        let objects = reader
            .manifest
            .objects
            .iter()
            .map(ObjectInfo::from)
            .collect();
        Ok(Self {
            frames,
            objects,
            noise: reader.manifest.noise.or_else(|| {
                reader
                    .manifest
                    .import
                    .as_ref()
                    .and_then(noise_estimated_from_import)
            }),
            source,
        })
    }
}

/// The noise of an imported scan as far as the data tells it: the importer's reprojection
/// check measured the scatter of overlapping frames' depth where they agree
/// ([`ImportRecord::point_scatter_m`]: depth noise and relative pose error together). The
/// result is a depth noise of that constant sigma (at least 1 mm) and no pose noise; `None`
/// when the check compared no frames.
pub fn noise_estimated_from_import(record: &ImportRecord) -> Option<NoiseConfig> {
    let sigma = record.point_scatter_m?;
    if !(sigma.is_finite() && sigma >= 0.0) {
        return None;
    }
    let mut noise = NoiseConfig::none();
    noise.depth.sigma0_m = sigma.max(0.001);
    Some(noise)
}

impl TrainingData for InMemoryData {
    fn frame_count(&self) -> usize {
        self.frames.len()
    }
    fn frame(&self, i: usize) -> &PreparedFrame {
        &self.frames[i]
    }
    fn objects(&self) -> &[ObjectInfo] {
        &self.objects
    }
    fn noise(&self) -> Option<&NoiseConfig> {
        self.noise.as_ref()
    }
    fn source(&self) -> &str {
        &self.source
    }
}
