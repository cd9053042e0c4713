//! [`OnlineMapper`]: a USA-Net map kept up to date from the robot's own frames.
//!
//! Each observed frame (depth back-projected with the *reported* pose, the class sensor
//! standing in for a detector) is carved into the [`ExploredGrid`] and joins the bounded
//! [`FrameReplay`]; the trainer then takes the replay as its data (a warm start: the
//! network, its Adam moments and the step count carry over; the per-frame clouds, the fused
//! target cloud and the `estimated` SDF-bias correction are rebuilt from the frames seen so
//! far) and runs a fixed number of optimizer steps. Deterministic by `map.seed`: batches
//! depend on the seed, the step and the frames, the grid on integer counts.

use std::sync::Arc;

use crate::embed::{Embedder, cosine_similarity};
use crate::map::{ObjectInfo, PreparedFrame, Trainer, TrainingData, target_embeddings};
use crate::math::{Vec2, Vec3};
use crate::sensor::{Camera, Intrinsics, NoiseConfig};

use super::{AgentError, ExploredGrid, FrameReplay, OnlineMapConfig};

/// What the map predicts at a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointClass {
    /// The predicted signed distance, metres.
    pub sdf_m: f32,
    /// Index (into the mapper's objects) of the target most similar to the predicted
    /// embedding.
    pub object: usize,
    /// Its cosine similarity.
    pub similarity: f32,
}

/// The online USA-Net map (see the module docs).
pub struct OnlineMapper {
    config: OnlineMapConfig,
    embedder: Arc<dyn Embedder>,
    replay: FrameReplay,
    trainer: Option<Trainer>,
    explored: Option<ExploredGrid>,
    /// Per object: the row of its target in `targets`.
    target_of_object: Vec<usize>,
    /// The distinct unit targets.
    targets: Vec<Vec<f32>>,
    frames_seen: u64,
}

impl std::fmt::Debug for OnlineMapper {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("OnlineMapper")
            .field("frames_seen", &self.frames_seen)
            .field("replay", &self.replay.len())
            .finish()
    }
}

impl OnlineMapper {
    /// A mapper for a detector of `objects` (their `instance_id`s are the ids the frames'
    /// pixels carry; the env's category ids when fed by [`frame_from_depth`]), whose texts
    /// `embedder` embeds as the semantic targets; `noise` is the sensor's noise model when
    /// known (the bias correction's input).
    ///
    /// # Errors
    /// A bad config, or the embedder failing on the objects' texts.
    pub fn new(
        config: OnlineMapConfig,
        objects: Vec<ObjectInfo>,
        noise: Option<NoiseConfig>,
        embedder: Arc<dyn Embedder>,
    ) -> Result<Self, AgentError> {
        config.validate()?;
        if embedder.dim() != config.map.embedding_dim {
            return Err(AgentError::config(
                "map.map.embedding_dim",
                format!(
                    "expected the text encoder's dimension {}, found {}",
                    embedder.dim(),
                    config.map.embedding_dim
                ),
            ));
        }
        let (targets, rows) =
            target_embeddings(&objects, config.map.semantic_target, embedder.as_ref())?;
        Ok(Self {
            replay: FrameReplay::new(config.replay_frames, objects, noise, "online map"),
            target_of_object: rows.iter().map(|&r| r as usize).collect(),
            targets,
            config,
            embedder,
            trainer: None,
            explored: None,
            frames_seen: 0,
        })
    }

    /// The config.
    pub fn config(&self) -> &OnlineMapConfig {
        &self.config
    }

    /// The detector's objects.
    pub fn objects(&self) -> &[ObjectInfo] {
        self.replay.objects()
    }

    /// The floor plan seen so far (`None` before the first frame).
    pub fn explored(&self) -> Option<&ExploredGrid> {
        self.explored.as_ref()
    }

    /// The trainer (`None` before the first frame with a valid pixel).
    pub fn trainer(&self) -> Option<&Trainer> {
        self.trainer.as_ref()
    }

    /// Frames observed so far.
    pub fn frames_seen(&self) -> u64 {
        self.frames_seen
    }

    /// Frames in the replay.
    pub fn replay_len(&self) -> usize {
        self.replay.len()
    }

    /// Marks the robot's footprint (centre `p`, radius `radius_m`) as free: it stands there.
    /// Frames seen before any call start the grid at their camera.
    pub fn mark_visited(&mut self, p: Vec2, radius_m: f32, floor_z: f32) -> Result<(), AgentError> {
        self.explored_or_new(p, floor_z)?.mark_visited(p, radius_m);
        Ok(())
    }

    fn explored_or_new(
        &mut self,
        start: Vec2,
        floor_z: f32,
    ) -> Result<&mut ExploredGrid, AgentError> {
        if self.explored.is_none() {
            self.explored = Some(ExploredGrid::new(
                self.config.explored.clone(),
                start,
                floor_z,
            )?);
        }
        self.explored
            .as_mut()
            .ok_or_else(|| AgentError::Observation("no explored grid".into()))
    }

    /// Marks the cell at `p` occupied (a bump, see [`ExploredGrid::mark_obstacle`]).
    ///
    /// # Errors
    /// A bad explored-grid config.
    pub fn mark_obstacle(&mut self, p: Vec2, floor_z: f32) -> Result<(), AgentError> {
        self.explored_or_new(p, floor_z)?.mark_obstacle(p);
        Ok(())
    }

    /// Takes one frame: carves it into the explored grid (over a floor at `floor_z`), adds it
    /// to the replay and trains `train_steps_per_frame` steps. Returns the milliseconds the
    /// optimizer steps took.
    ///
    /// # Errors
    /// Training errors.
    pub fn observe(
        &mut self,
        frame: PreparedFrame,
        heading_rad: f32,
        floor_z: f32,
    ) -> Result<f64, AgentError> {
        self.frames_seen += 1;
        let origin = frame.origin;
        self.explored_or_new(origin.truncate(), floor_z)?
            .add_rays(origin, &frame.points);
        if frame.points.is_empty() {
            return Ok(0.0);
        }
        self.replay.push(frame, heading_rad);
        match &mut self.trainer {
            Some(t) => {
                let bias = self
                    .frames_seen
                    .is_multiple_of(self.config.bias_every_frames);
                t.set_frames(&self.replay, bias)?;
            }
            None => {
                self.trainer = Some(Trainer::new(
                    self.config.map.clone(),
                    &self.replay,
                    self.embedder.as_ref(),
                )?);
            }
        }
        let t0 = std::time::Instant::now();
        if let Some(t) = &mut self.trainer {
            for _ in 0..self.config.train_steps_per_frame {
                t.step(&self.replay)?;
            }
        }
        Ok(t0.elapsed().as_secs_f64() * 1000.0)
    }

    /// The map's prediction at each point (empty before any training).
    ///
    /// # Errors
    /// [`crate::map::MapError::Readback`].
    pub fn classify(&self, points: &[Vec3]) -> Result<Vec<PointClass>, AgentError> {
        let Some(t) = &self.trainer else {
            return Ok(Vec::new());
        };
        let w = self.config.map.output_width();
        let out = t.outputs(points)?;
        Ok(out
            .chunks(w)
            .map(|r| {
                let e = &r[1..];
                let (mut best, mut best_s) = (0, f32::NEG_INFINITY);
                for (k, target) in self.targets.iter().enumerate() {
                    let s = cosine_similarity(e, target);
                    if s > best_s {
                        (best, best_s) = (k, s);
                    }
                }
                let object = self
                    .target_of_object
                    .iter()
                    .position(|&row| row == best)
                    .unwrap_or(0);
                PointClass {
                    sdf_m: r[0],
                    object,
                    similarity: best_s,
                }
            })
            .collect())
    }

    /// The map's signed distance at each point, metres (empty before any training).
    ///
    /// # Errors
    /// [`crate::map::MapError::Readback`].
    pub fn sdf(&self, points: &[Vec3]) -> Result<Vec<f32>, AgentError> {
        let Some(t) = &self.trainer else {
            return Ok(Vec::new());
        };
        let w = self.config.map.output_width();
        Ok(t.outputs(points)?.chunks(w).map(|r| r[0]).collect())
    }

    /// Cosine similarity of the predicted embedding at each point to the targets of the
    /// objects `goal` (indices into [`Self::objects`]): the best over them.
    ///
    /// # Errors
    /// [`crate::map::MapError::Readback`].
    pub fn goal_similarity(&self, points: &[Vec3], goal: &[usize]) -> Result<Vec<f32>, AgentError> {
        let Some(t) = &self.trainer else {
            return Ok(Vec::new());
        };
        let rows: Vec<&Vec<f32>> = goal
            .iter()
            .filter_map(|&o| self.target_of_object.get(o))
            .filter_map(|&r| self.targets.get(r))
            .collect();
        let w = self.config.map.output_width();
        Ok(t.outputs(points)?
            .chunks(w)
            .map(|r| {
                rows.iter()
                    .map(|q| cosine_similarity(&r[1..], q))
                    .fold(-1.0, f32::max)
            })
            .collect())
    }
}

/// A frame for the mapper from an observation's arrays: every `stride`-th pixel of every
/// `stride`-th row with a valid depth (`> 0`), back-projected through `intrinsics` from the
/// Stretch head camera at the *reported* pose `[x_m, y_m, yaw_rad]` over a floor at
/// `floor_z`, pitched by `pitch_rad`; each point carries its pixel's id in `ids` (the class
/// sensor's category id; 0 = none).
///
/// # Shapes
/// `depth_m` and `ids`: `intrinsics.height * intrinsics.width`, row-major.
///
/// # Errors
/// [`AgentError::Observation`] when the arrays do not have one value per pixel.
pub fn frame_from_depth(
    depth_m: &[f32],
    ids: &[u32],
    intrinsics: &Intrinsics,
    reported_pose: [f32; 3],
    floor_z: f32,
    pitch_rad: f32,
    stride: usize,
) -> Result<(PreparedFrame, Camera), AgentError> {
    let (w, h) = (intrinsics.width as usize, intrinsics.height as usize);
    if depth_m.len() != w * h || ids.len() != w * h {
        return Err(AgentError::Observation(format!(
            "expected {w}x{h} = {} depth values and ids, found {} and {}",
            w * h,
            depth_m.len(),
            ids.len()
        )));
    }
    let [x, y, yaw] = reported_pose;
    let camera = Camera::stretch_head(*intrinsics, x, y, floor_z, yaw, pitch_rad);
    let stride = stride.max(1);
    let mut points = Vec::new();
    let mut instance_ids = Vec::new();
    for v in (0..h).step_by(stride) {
        for u in (0..w).step_by(stride) {
            let i = v * w + u;
            let d = depth_m[i];
            if d > 0.0 && d.is_finite() {
                points.push(
                    camera
                        .world_from_camera
                        .transform_point3(intrinsics.unproject(u as u32, v as u32, d)),
                );
                instance_ids.push(ids[i]);
            }
        }
    }
    Ok((
        PreparedFrame {
            origin: camera.position(),
            points,
            instance_ids,
        },
        camera,
    ))
}
