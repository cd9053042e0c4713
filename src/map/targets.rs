//! [`sample_batch`]: free-space (and behind-surface) samples along camera rays with their
//! SDF and semantic targets from nearest back-projected points.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::math::Vec3;

use super::{BiasTable, KdTree, MapConfig, SdfTargetSource, TrainingData};

/// One training batch.
///
/// # Shapes
/// - `points`, `sdf_m`, `object`: `config.samples_per_batch`
/// - the first `config.contrastive_samples` samples enter the contrastive loss.
#[derive(Clone, Debug, PartialEq)]
pub struct Batch {
    /// Sample positions, world frame.
    pub points: Vec<Vec3>,
    /// SDF targets (bias-corrected when free space; negative behind surfaces), metres.
    pub sdf_m: Vec<f32>,
    /// Index (into the data's objects) of the nearest surface point's object.
    pub object: Vec<u32>,
}

/// The batch's surface cloud: the strided points of the chosen frames and their object
/// indices.
pub(crate) fn frame_cloud(
    data: &dyn TrainingData,
    frames: &[usize],
    points_per_frame: usize,
    id_to_object: &dyn Fn(u32) -> u32,
) -> (Vec<Vec3>, Vec<u32>) {
    let mut cloud = Vec::new();
    let mut objects = Vec::new();
    for &f in frames {
        let fr = data.frame(f);
        let stride = fr.points.len().div_ceil(points_per_frame).max(1);
        for i in (0..fr.points.len()).step_by(stride) {
            cloud.push(fr.points[i]);
            objects.push(id_to_object(fr.instance_ids[i]));
        }
    }
    (cloud, objects)
}

/// Ray samples of one batch before their targets: the chosen frames, the points and which
/// of them lie behind the observed surface.
pub(crate) struct Samples {
    pub(crate) frames: Vec<usize>,
    pub(crate) points: Vec<Vec3>,
    pub(crate) behind: Vec<bool>,
}

/// The sampling half of [`sample_batch`] (deterministic in `(config.seed, step)`).
pub(crate) fn sample_points(data: &dyn TrainingData, config: &MapConfig, step: u64) -> Samples {
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    rng.set_stream(step);
    // Frames are drawn among those with a valid pixel (a look-up frame into a scene without
    // a ceiling has none), so every batch has samples.
    let valid: Vec<usize> = (0..data.frame_count())
        .filter(|&f| !data.frame(f).points.is_empty())
        .collect();
    let frames: Vec<usize> = if valid.is_empty() {
        Vec::new()
    } else {
        (0..config.frames_per_batch)
            .map(|_| valid[rng.random_range(0..valid.len())])
            .collect()
    };
    let mut points = Vec::with_capacity(config.samples_per_batch);
    let mut behind = Vec::with_capacity(config.samples_per_batch);
    let balanced = (config.contrastive_balance < 1.0 && !frames.is_empty())
        .then(|| ObjectPixels::new(data, &frames, config.contrastive_balance));
    if !frames.is_empty() {
        for i in 0..config.samples_per_batch {
            let contrastive = i < config.contrastive_samples;
            let (fr, s) = match (&balanced, contrastive) {
                (Some(pixels), true) => {
                    let (f, k) = pixels.draw(&mut rng);
                    let fr = data.frame(f);
                    let s = fr.points[k];
                    (fr, s)
                }
                _ => {
                    let fr = data.frame(frames[rng.random_range(0..frames.len())]);
                    let s = fr.points[rng.random_range(0..fr.points.len())];
                    (fr, s)
                }
            };
            let ray = s - fr.origin;
            if contrastive && config.contrastive_band_m > 0.0 {
                let back = (rng.random::<f32>() * config.contrastive_band_m).min(ray.length());
                points.push(s - ray.normalize_or_zero() * back);
                behind.push(false);
            } else if rng.random::<f32>() < config.behind_fraction {
                let delta = rng.random::<f32>() * config.behind_max_m;
                points.push(s + ray.normalize_or_zero() * delta);
                behind.push(true);
            } else {
                let frac = config.min_depth_fraction
                    + (1.0 - config.min_depth_fraction) * rng.random::<f32>();
                points.push(fr.origin + ray * frac);
                behind.push(false);
            }
        }
    }
    Samples {
        frames,
        points,
        behind,
    }
}

/// The valid pixels of a batch's frames grouped by object, with the cumulative weights of
/// drawing each object (pixel count to the power `balance`).
struct ObjectPixels {
    /// Per object (in instance-id order): its `(frame, pixel)` pairs.
    pixels: Vec<Vec<(usize, usize)>>,
    /// Cumulative draw weights, same order.
    cumulative: Vec<f64>,
}

impl ObjectPixels {
    fn new(data: &dyn TrainingData, frames: &[usize], balance: f32) -> Self {
        let mut by_object: std::collections::BTreeMap<u32, Vec<(usize, usize)>> =
            std::collections::BTreeMap::new();
        let mut distinct = frames.to_vec();
        distinct.sort_unstable();
        distinct.dedup();
        for f in distinct {
            let fr = data.frame(f);
            for (k, id) in fr.instance_ids.iter().enumerate().take(fr.points.len()) {
                by_object.entry(*id).or_default().push((f, k));
            }
        }
        let pixels: Vec<Vec<(usize, usize)>> = by_object.into_values().collect();
        let mut total = 0.0;
        let cumulative = pixels
            .iter()
            .map(|p| {
                total += (p.len() as f64).powf(f64::from(balance));
                total
            })
            .collect();
        Self { pixels, cumulative }
    }

    /// A `(frame, pixel)`: an object by weight, then one of its pixels uniformly.
    fn draw(&self, rng: &mut ChaCha8Rng) -> (usize, usize) {
        let total = self.cumulative.last().copied().unwrap_or(0.0);
        let u = rng.random::<f64>() * total;
        let o = self
            .cumulative
            .partition_point(|&c| c <= u)
            .min(self.pixels.len().saturating_sub(1));
        let p = &self.pixels[o];
        p[rng.random_range(0..p.len())]
    }
}

/// The target half of [`sample_batch`]: nearest points of `tree` (whose point `i` belongs
/// to object `objects[i]`), in parallel; the result does not depend on the thread count.
pub(crate) fn batch_targets(
    samples: Samples,
    tree: &KdTree,
    objects: &[u32],
    bias: &BiasTable,
) -> Batch {
    let targets: Vec<(f32, u32)> = samples
        .points
        .par_iter()
        .zip(&samples.behind)
        .with_min_len(256)
        .map(|(p, &b)| match tree.nearest(*p) {
            Some((i, d)) if b => (-d, objects[i]),
            Some((i, d)) => (d + bias.correction(d), objects[i]),
            None => (0.0, 0),
        })
        .collect();
    Batch {
        points: samples.points,
        sdf_m: targets.iter().map(|t| t.0).collect(),
        object: targets.iter().map(|t| t.1).collect(),
    }
}

/// Draws batch number `step`: `frames_per_batch` frames, then per sample a frame and a valid
/// pixel of it, a point at a uniform fraction of the ray `[min_depth_fraction, 1]` (or, with
/// probability `behind_fraction`, up to `behind_max_m` behind the surface; the first
/// `contrastive_samples` within `contrastive_band_m` in front of it), and its targets
/// from the nearest point of the batch cloud (or of `global`, with its object indices).
/// Deterministic in `(config.seed, step)`.
pub fn sample_batch(
    data: &dyn TrainingData,
    config: &MapConfig,
    step: u64,
    bias: &BiasTable,
    id_to_object: &(dyn Fn(u32) -> u32 + Sync),
    global: Option<(&KdTree, &[u32])>,
) -> Batch {
    let samples = sample_points(data, config, step);
    match (config.sdf_target, global) {
        (SdfTargetSource::Global, Some((tree, objects))) => {
            batch_targets(samples, tree, objects, bias)
        }
        _ => {
            let (cloud, objects) =
                frame_cloud(data, &samples.frames, config.points_per_frame, id_to_object);
            batch_targets(samples, &KdTree::new(&cloud), &objects, bias)
        }
    }
}
