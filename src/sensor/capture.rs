//! Capturing a scan: scan poses → rendered frames → noise → reported poses, and fusing frames
//! into a world point cloud.

use std::sync::Arc;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::math::Vec3;
use crate::physics::PhysicsScene;
use crate::scene::Scene;

use super::camera::{Camera, Intrinsics};
use super::dataset::{CapturedFrame, DATASET_VERSION, Manifest, ObjectEntry};
use super::error::SensorError;
use super::noise::{NoiseConfig, NoiseModel};
use super::renderer::Renderer;
use super::trajectory::{ScanConfig, TrajectoryError, scan_trajectory};

/// What to capture. Defaults in brackets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CaptureConfig {
    /// Downward frames, one per scan pose (the look-up frames come on top) [240].
    pub frames: usize,
    /// Image width [160, the training resolution].
    pub width: u32,
    /// Image height [120].
    pub height: u32,
    /// Camera pitch, degrees, positive up [-20: the head camera looks down at the floor and
    /// furniture].
    pub pitch_deg: f32,
    /// Every `look_up_every`-th pose (the first included) also takes a frame with the head
    /// tilted up to `look_up_pitch_deg`, right after its downward frame: the downward view
    /// never reaches the ceiling or the tops of the walls (at pitch -20 degrees the D435's
    /// upper edge looks 9 degrees up, so a wall is seen above ~1.8 m only from beyond its
    /// 3 m range). 0 = never [3].
    pub look_up_every: usize,
    /// Pitch of the look-up frames, degrees, positive up [30: the image spans 1 to 59
    /// degrees up].
    pub look_up_pitch_deg: f32,
    /// Noise applied to depth and the reported pose [the `realsense` preset].
    pub noise: NoiseConfig,
    /// How the scan trajectory is laid out.
    pub scan: ScanConfig,
}

impl Default for CaptureConfig {
    fn default() -> Self {
        Self {
            frames: 240,
            width: 160,
            height: 120,
            pitch_deg: -20.0,
            look_up_every: 3,
            look_up_pitch_deg: 30.0,
            noise: NoiseConfig::realsense(),
            scan: ScanConfig::default(),
        }
    }
}

/// Why a capture failed.
#[derive(Debug, thiserror::Error)]
pub enum CaptureError {
    /// The scan trajectory could not be planned.
    #[error(transparent)]
    Trajectory(#[from] TrajectoryError),
    /// A sensor parameter is invalid.
    #[error(transparent)]
    Sensor(#[from] SensorError),
    /// The frame count is zero.
    #[error("capture needs at least one frame")]
    NoFrames,
    /// A capture parameter is out of range.
    #[error("capture config `{field}`: {message}")]
    Config {
        /// The field.
        field: &'static str,
        /// What is expected.
        message: String,
    },
}

impl CaptureConfig {
    /// The camera: a D435 field of view at `width x height`.
    pub fn intrinsics(&self) -> Intrinsics {
        Intrinsics::d435(self.width, self.height)
    }

    /// Frames a capture returns: `frames` plus one look-up frame every `look_up_every` poses.
    pub fn total_frames(&self) -> usize {
        if self.look_up_every == 0 {
            self.frames
        } else {
            self.frames + self.frames.div_ceil(self.look_up_every)
        }
    }
}

/// Captures [`CaptureConfig::total_frames`] frames of `scene` along a collision-free scan:
/// `config.frames` poses are chosen evenly along the scan trajectory (each with its look-up
/// frame when due), rendered in parallel from the true poses, then corrupted in order by the
/// noise model (so the result is the same for any thread count).
///
/// # Errors
/// [`CaptureError`] when no trajectory exists or a parameter is invalid.
pub fn capture(
    scene: Arc<Scene>,
    physics: &PhysicsScene,
    config: &CaptureConfig,
    progress: &dyn crate::progress::Progress,
) -> Result<Vec<CapturedFrame>, CaptureError> {
    if config.frames == 0 {
        return Err(CaptureError::NoFrames);
    }
    for (field, v) in [
        ("pitch_deg", config.pitch_deg),
        ("look_up_pitch_deg", config.look_up_pitch_deg),
    ] {
        if !(v.is_finite() && v.abs() < 90.0) {
            return Err(CaptureError::Config {
                field,
                message: format!("must be finite and within (-90, 90) degrees, found {v}"),
            });
        }
    }
    let intrinsics = config.intrinsics();
    intrinsics.validate()?;
    let mut noise = NoiseModel::new(config.noise)?;
    let scan = scan_trajectory(physics, config.frames, &config.scan)?;
    let n = scan.poses.len();
    let picks: Vec<usize> = (0..config.frames)
        .map(|k| {
            if config.frames == 1 {
                0
            } else {
                k * (n - 1) / (config.frames - 1)
            }
        })
        .collect();
    let renderer = Renderer::new(scene);
    let floor_z = physics.floor_z();
    let pitch = config.pitch_deg.to_radians();
    let up = config.look_up_pitch_deg.to_radians();
    let cameras: Vec<Camera> = picks
        .iter()
        .enumerate()
        .flat_map(|(k, &i)| {
            let p = scan.poses[i];
            let look_up = config.look_up_every > 0 && k % config.look_up_every == 0;
            std::iter::once(pitch)
                .chain(look_up.then_some(up))
                .map(move |pitch| Camera::stretch_head(intrinsics, p.x, p.y, floor_z, p.yaw, pitch))
        })
        .collect();
    progress.set_total(cameras.len() as u64);
    let frames: Vec<_> = cameras
        .par_iter()
        .map(|c| {
            let f = renderer.render(c);
            progress.advance(1);
            f
        })
        .collect();
    Ok(frames
        .into_iter()
        .zip(&cameras)
        .map(|(mut frame, camera)| {
            let reported = noise.apply(&mut frame, &camera.world_from_camera);
            CapturedFrame {
                frame,
                world_from_camera: reported,
                world_from_camera_true: Some(camera.world_from_camera),
            }
        })
        .collect())
}

/// A point of a fused cloud: world position and the instance id of the object it lies on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CloudPoint {
    /// World position, metres.
    pub position: Vec3,
    /// Instance id seen at the pixel (0 = unknown).
    pub instance_id: u32,
}

/// Back-projects the valid pixels of one frame with `intrinsics`, using the reported pose (what
/// a robot knows) or, with `true_pose`, the pose it was rendered from (the reported one when the
/// true pose is unknown, as in an imported scan).
pub fn frame_points(
    frame: &CapturedFrame,
    intrinsics: &Intrinsics,
    true_pose: bool,
) -> Vec<CloudPoint> {
    let pose = if true_pose {
        frame
            .world_from_camera_true
            .unwrap_or(frame.world_from_camera)
    } else {
        frame.world_from_camera
    };
    let f = &frame.frame;
    let mut out = Vec::new();
    for v in 0..f.height {
        for u in 0..f.width {
            let i = f.index(u, v);
            if !f.is_valid(i) {
                continue;
            }
            let p = pose.transform_point3(intrinsics.unproject(u, v, f.depth_m[i]));
            out.push(CloudPoint {
                position: p,
                instance_id: f.instance_id[i],
            });
        }
    }
    out
}

/// Fuses all frames into one world point cloud (see [`frame_points`]).
pub fn fuse_point_cloud(
    frames: &[CapturedFrame],
    intrinsics: &Intrinsics,
    true_pose: bool,
) -> Vec<CloudPoint> {
    frames
        .par_iter()
        .map(|f| frame_points(f, intrinsics, true_pose))
        .collect::<Vec<_>>()
        .into_iter()
        .flatten()
        .collect()
}
impl Manifest {
    /// The manifest of `frames` frames captured from `scene` (read from the file `scene_path`,
    /// scene `scene_name` inside it) with `config`: millimetre depth, the noise seed as the
    /// capture seed.
    pub fn for_capture(
        scene_path: String,
        scene_name: Option<String>,
        scene: &crate::scene::Scene,
        config: &CaptureConfig,
        frames: usize,
    ) -> Self {
        Self {
            version: DATASET_VERSION,
            scene: scene_path,
            scene_name,
            noise: Some(config.noise),
            intrinsics: config.intrinsics(),
            frames,
            depth_scale_m: 0.001,
            objects: scene.objects.iter().map(ObjectEntry::from).collect(),
            seed: config.noise.seed,
            import: None,
        }
    }
}
