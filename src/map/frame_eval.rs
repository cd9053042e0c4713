//! [`evaluate_on_frames`]: a map measured without a mesh, for a real scan: the depth its
//! surface predicts along the pixel rays of held-out frames against the depth measured there,
//! and how much of the floor plan the scan covered.

use serde::{Deserialize, Serialize};

use crate::math::{Affine3A, Vec3};
use crate::sensor::{CapturedFrame, Intrinsics};

use super::{MapError, TrainedMap};

/// How [`evaluate_on_frames`] casts rays through the map.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FrameEvalConfig {
    /// Every this many pixels in each direction is compared [4].
    pub pixel_stride: u32,
    /// Sphere tracing starts this far along the ray, metres [0.1].
    pub near_m: f32,
    /// ... and gives up this far, metres [10].
    pub far_m: f32,
    /// A ray hits the surface where the SDF falls below this, metres [0.01].
    pub hit_m: f32,
    /// At most this many tracing steps per ray [128].
    pub max_steps: usize,
    /// Predicted and measured depth agree within this plus `tolerance_rel` of the depth [0.05].
    pub tolerance_m: f32,
    /// Relative part of the tolerance [0.05].
    pub tolerance_rel: f32,
}

impl Default for FrameEvalConfig {
    fn default() -> Self {
        Self {
            pixel_stride: 4,
            near_m: 0.1,
            far_m: 10.0,
            hit_m: 0.01,
            max_steps: 128,
            tolerance_m: 0.05,
            tolerance_rel: 0.05,
        }
    }
}

/// What [`evaluate_on_frames`] measured.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameEval {
    /// Frames compared.
    pub frames: usize,
    /// Pixels with a measured depth compared.
    pub pixels: usize,
    /// Mean absolute difference between the map's depth and the measured one, over pixels
    /// whose ray found the map's surface, metres.
    pub depth_mae_m: f32,
    /// Median of the same, metres.
    pub depth_median_m: f32,
    /// Share of compared pixels whose map depth agrees within the tolerance.
    pub depth_agreement: f32,
    /// Share of compared pixels whose ray found no surface before the far limit.
    pub missed: f32,
    /// Floor area the scan observed (cells of the map's observed space with a hit or a
    /// miss), m^2; `None` when the map keeps no observed space.
    pub observed_area_m2: Option<f32>,
    /// Share of the observed space's bounding rectangle that was observed.
    pub observed_share: Option<f32>,
}

/// Sphere-traces the map along every `pixel_stride`-th pixel ray of `frames` (each seen with
/// `intrinsics` from its reported pose) and compares the depth where the SDF first falls
/// below `hit_m` with the measured depth. Use frames the map was not trained on (`usanet
/// train --hold-out-every K` leaves them out).
///
/// # Errors
/// A map query that fails, or no frame with a valid pixel.
pub fn evaluate_on_frames(
    map: &TrainedMap,
    frames: &[CapturedFrame],
    intrinsics: &Intrinsics,
    config: &FrameEvalConfig,
) -> Result<FrameEval, MapError> {
    let stride = config.pixel_stride.max(1);
    let (mut errors, mut missed, mut agree) = (Vec::new(), 0usize, 0usize);
    for f in frames {
        let (origin, dirs, measured) = rays(&f.frame, intrinsics, &f.world_from_camera, stride);
        let depth = trace(map, origin, &dirs, config)?;
        for (d, m) in depth.iter().zip(&measured) {
            match d {
                Some(d) => {
                    let e = (d - m).abs();
                    agree += usize::from(e <= config.tolerance_m + config.tolerance_rel * m);
                    errors.push(e);
                }
                None => missed += 1,
            }
        }
    }
    let pixels = errors.len() + missed;
    if pixels == 0 {
        return Err(MapError::Data {
            message: "no held-out frame has a valid depth pixel to compare".into(),
        });
    }
    let mae = errors.iter().sum::<f32>() / errors.len().max(1) as f32;
    errors.sort_by(f32::total_cmp);
    let (area, share) = match map.observed() {
        Some(o) => {
            let bins = o.config.bins();
            let seen = (0..o.width * o.height)
                .filter(|&i| {
                    (0..bins).any(|b| o.hits[i * bins + b] > 0 || o.misses[i * bins + b] > 0)
                })
                .count();
            let cell = o.cell_m();
            (
                Some(seen as f32 * cell * cell),
                Some(seen as f32 / (o.width * o.height).max(1) as f32),
            )
        }
        None => (None, None),
    };
    Ok(FrameEval {
        frames: frames.len(),
        pixels,
        depth_mae_m: mae,
        depth_median_m: errors.get(errors.len() / 2).copied().unwrap_or(f32::NAN),
        depth_agreement: agree as f32 / pixels as f32,
        missed: missed as f32 / pixels as f32,
        observed_area_m2: area,
        observed_share: share,
    })
}

/// The world-frame ray directions (unit optical-axis component) of every `stride`-th valid
/// pixel and their measured depths.
fn rays(
    frame: &crate::sensor::Frame,
    intrinsics: &Intrinsics,
    pose: &Affine3A,
    stride: u32,
) -> (Vec3, Vec<Vec3>, Vec<f32>) {
    let (mut dirs, mut depth) = (Vec::new(), Vec::new());
    for v in (0..frame.height).step_by(stride as usize) {
        for u in (0..frame.width).step_by(stride as usize) {
            let d = frame.depth_m[frame.index(u, v)];
            if d > 0.0 {
                dirs.push(pose.transform_vector3(intrinsics.pixel_direction(u, v)));
                depth.push(d);
            }
        }
    }
    (pose.translation.into(), dirs, depth)
}

/// Sphere tracing of all rays at once (batched map queries): the optical-axis depth of the
/// first point with SDF below `hit_m`, or `None`.
fn trace(
    map: &TrainedMap,
    origin: Vec3,
    dirs: &[Vec3],
    config: &FrameEvalConfig,
) -> Result<Vec<Option<f32>>, MapError> {
    // Ray parameter along the un-normalised direction = optical-axis depth.
    let lens: Vec<f32> = dirs.iter().map(|d| d.length()).collect();
    let mut t: Vec<f32> = lens.iter().map(|l| config.near_m / l).collect();
    let mut out: Vec<Option<f32>> = vec![None; dirs.len()];
    let mut active: Vec<usize> = (0..dirs.len()).collect();
    for _ in 0..config.max_steps {
        if active.is_empty() {
            break;
        }
        let pts: Vec<Vec3> = active.iter().map(|&i| origin + dirs[i] * t[i]).collect();
        let sdf = map.try_sdf(&pts)?;
        let mut next = Vec::with_capacity(active.len());
        for (&i, s) in active.iter().zip(&sdf) {
            if *s < config.hit_m {
                out[i] = Some(t[i]);
                continue;
            }
            t[i] += 0.9 * s / lens[i];
            if t[i] * lens[i] <= config.far_m {
                next.push(i);
            }
        }
        active = next;
    }
    Ok(out)
}
