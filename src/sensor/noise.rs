//! The sensor noise model: RealSense-like depth noise and noisy reported poses.
//!
//! Depth (per valid pixel, in this order): range limits on the true depth (outside =
//! invalid), edge dropout at depth discontinuities, random dropout, Gaussian noise with
//! `sigma(z) = sigma0 + k z^2` (stereo error grows with the square of the distance), then
//! quantisation. Invalid pixels get depth 0; colour and instance ids are left as rendered (the
//! colour camera and the ground-truth labels do not drop out with the depth).
//!
//! Pose: the image is rendered from the true pose; the pose *reported* with the frame is
//! `position + drift + N(0, sigma_t^2 I)` and `R_z(drift_yaw) * exp(N(0, sigma_r^2 I)) * R`,
//! where the drift is a random walk over frames (per-frame steps `drift_*`).
//!
//! Seeded and deterministic: frame `i` draws from a ChaCha8 stream selected by `i`, so results
//! do not depend on threads or timing. Presets: [`NoiseConfig::none`],
//! [`NoiseConfig::realsense`] (the default), [`NoiseConfig::realsense_bad_pose`].

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use crate::math::{Affine3A, Mat3, Quat, Vec3};

use super::error::SensorError;
use super::frame::Frame;

/// Depth noise parameters. Defaults: an Intel RealSense D435 (about 1.7 % RMS at 2 m).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DepthNoiseConfig {
    /// Noise standard deviation at zero distance, metres (default 0.002).
    pub sigma0_m: f32,
    /// Quadratic growth `k` of the standard deviation, 1/metre (default 0.008, so
    /// `sigma(2 m) = 0.034 m`).
    pub k_per_m: f32,
    /// Closest valid true depth, metres (default 0.3).
    pub min_range_m: f32,
    /// Farthest valid true depth, metres (default 3.0).
    pub max_range_m: f32,
    /// Probability that a valid pixel drops out at random (default 0.01).
    pub dropout_prob: f32,
    /// Probability that a pixel on a depth edge drops out (default 0.5).
    pub edge_dropout_prob: f32,
    /// A pixel is on an edge when a 4-neighbour's true depth differs by more than this fraction
    /// of its own depth, or the neighbour has no depth (default 0.05).
    pub edge_threshold_rel: f32,
    /// Depth quantisation step, metres; 0 = none (default 0.001).
    pub quantization_m: f32,
}

impl Default for DepthNoiseConfig {
    fn default() -> Self {
        Self {
            sigma0_m: 0.002,
            k_per_m: 0.008,
            min_range_m: 0.3,
            max_range_m: 3.0,
            dropout_prob: 0.01,
            edge_dropout_prob: 0.5,
            edge_threshold_rel: 0.05,
            quantization_m: 0.001,
        }
    }
}

impl DepthNoiseConfig {
    /// No depth noise, no limits: the rendered depth unchanged.
    pub fn exact() -> Self {
        Self {
            sigma0_m: 0.0,
            k_per_m: 0.0,
            min_range_m: 0.0,
            // No limit, but finite so the config round-trips through JSON and TOML.
            max_range_m: f32::MAX,
            dropout_prob: 0.0,
            edge_dropout_prob: 0.0,
            edge_threshold_rel: 0.05,
            quantization_m: 0.0,
        }
    }

    /// The noise standard deviation (metres) at true depth `z_m`.
    pub fn sigma_m(&self, z_m: f32) -> f32 {
        self.sigma0_m + self.k_per_m * z_m * z_m
    }
}

/// Pose noise parameters of the reported pose. Defaults: good odometry (1 cm, 0.5 degrees per
/// frame, no drift).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PoseNoiseConfig {
    /// Per-frame translation noise, standard deviation per world axis, metres (default 0.01).
    pub translation_sigma_m: f32,
    /// Per-frame rotation noise, standard deviation of each axis-angle component, degrees
    /// (default 0.5).
    pub rotation_sigma_deg: f32,
    /// Random-walk drift of the position: standard deviation of each frame's step per
    /// horizontal world axis (x, y), metres (default 0).
    pub drift_translation_m: f32,
    /// Random-walk drift of the heading (about world Z): standard deviation of each frame's
    /// step, degrees (default 0).
    pub drift_yaw_deg: f32,
}

impl Default for PoseNoiseConfig {
    fn default() -> Self {
        Self {
            translation_sigma_m: 0.01,
            rotation_sigma_deg: 0.5,
            drift_translation_m: 0.0,
            drift_yaw_deg: 0.0,
        }
    }
}

impl PoseNoiseConfig {
    /// No pose noise.
    pub fn exact() -> Self {
        Self {
            translation_sigma_m: 0.0,
            rotation_sigma_deg: 0.0,
            drift_translation_m: 0.0,
            drift_yaw_deg: 0.0,
        }
    }
}

/// The full noise configuration. The default is the [`NoiseConfig::realsense`] preset.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NoiseConfig {
    /// Depth noise.
    pub depth: DepthNoiseConfig,
    /// Noise of the reported pose.
    pub pose: PoseNoiseConfig,
    /// Random seed (default 0).
    pub seed: u64,
}

impl Default for NoiseConfig {
    fn default() -> Self {
        Self::realsense()
    }
}

impl NoiseConfig {
    /// Exact data: depth and pose as rendered.
    pub fn none() -> Self {
        Self {
            depth: DepthNoiseConfig::exact(),
            pose: PoseNoiseConfig::exact(),
            seed: 0,
        }
    }

    /// A RealSense D435 with good odometry ([`DepthNoiseConfig::default`],
    /// [`PoseNoiseConfig::default`]).
    pub fn realsense() -> Self {
        Self {
            depth: DepthNoiseConfig::default(),
            pose: PoseNoiseConfig::default(),
            seed: 0,
        }
    }

    /// A RealSense D435 with poor localisation: 5 cm / 2 degrees per frame plus a drift of
    /// 5 mm and 0.2 degrees per frame.
    pub fn realsense_bad_pose() -> Self {
        Self {
            depth: DepthNoiseConfig::default(),
            pose: PoseNoiseConfig {
                translation_sigma_m: 0.05,
                rotation_sigma_deg: 2.0,
                drift_translation_m: 0.005,
                drift_yaw_deg: 0.2,
            },
            seed: 0,
        }
    }

    /// A preset by name: `none`, `realsense` or `realsense_bad_pose`.
    pub fn preset(name: &str) -> Result<Self, SensorError> {
        match name {
            "none" => Ok(Self::none()),
            "realsense" => Ok(Self::realsense()),
            "realsense_bad_pose" => Ok(Self::realsense_bad_pose()),
            other => Err(SensorError::invalid(
                "noise preset",
                other,
                "one of none, realsense, realsense_bad_pose",
            )),
        }
    }

    /// Sets the seed.
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// Checks every field (finite, non-negative, probabilities in `[0, 1]`, ranges ordered).
    pub fn validate(&self) -> Result<(), SensorError> {
        let d = &self.depth;
        let p = &self.pose;
        let non_negative = [
            ("noise.depth.sigma0_m", d.sigma0_m),
            ("noise.depth.k_per_m", d.k_per_m),
            ("noise.depth.min_range_m", d.min_range_m),
            ("noise.depth.edge_threshold_rel", d.edge_threshold_rel),
            ("noise.depth.quantization_m", d.quantization_m),
            ("noise.pose.translation_sigma_m", p.translation_sigma_m),
            ("noise.pose.rotation_sigma_deg", p.rotation_sigma_deg),
            ("noise.pose.drift_translation_m", p.drift_translation_m),
            ("noise.pose.drift_yaw_deg", p.drift_yaw_deg),
        ];
        for (field, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(SensorError::invalid(field, v, "a finite value >= 0"));
            }
        }
        for (field, v) in [
            ("noise.depth.dropout_prob", d.dropout_prob),
            ("noise.depth.edge_dropout_prob", d.edge_dropout_prob),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(SensorError::invalid(field, v, "a probability in [0, 1]"));
            }
        }
        if d.max_range_m.is_nan() || d.max_range_m <= d.min_range_m {
            return Err(SensorError::invalid(
                "noise.depth.max_range_m",
                d.max_range_m,
                "a value > noise.depth.min_range_m (may be infinite)",
            ));
        }
        Ok(())
    }
}

/// Applies a [`NoiseConfig`] to a sequence of frames; holds the pose drift.
#[derive(Clone, Debug)]
pub struct NoiseModel {
    config: NoiseConfig,
    frame_index: u64,
    drift_translation: Vec3,
    drift_yaw_rad: f32,
}

impl NoiseModel {
    /// A model at frame 0 with zero drift; fails on an invalid config.
    pub fn new(config: NoiseConfig) -> Result<Self, SensorError> {
        config.validate()?;
        Ok(Self {
            config,
            frame_index: 0,
            drift_translation: Vec3::ZERO,
            drift_yaw_rad: 0.0,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &NoiseConfig {
        &self.config
    }

    /// Index of the next frame [`NoiseModel::apply`] will process.
    pub fn frame_index(&self) -> u64 {
        self.frame_index
    }

    /// Corrupts `frame`'s depth in place and returns the pose to report with it
    /// (`world_from_camera_true` is the pose the frame was rendered from). Advances the drift
    /// and the frame counter.
    pub fn apply(&mut self, frame: &mut Frame, world_from_camera_true: &Affine3A) -> Affine3A {
        let mut rng = ChaCha8Rng::seed_from_u64(self.config.seed);
        rng.set_stream(self.frame_index);
        self.frame_index += 1;
        self.apply_depth(frame, &mut rng);
        self.report_pose(world_from_camera_true, &mut rng)
    }

    fn apply_depth(&self, frame: &mut Frame, rng: &mut ChaCha8Rng) {
        let c = &self.config.depth;
        let (w, h) = (frame.width as usize, frame.height as usize);
        let truth = frame.depth_m.clone();
        let is_edge = |i: usize| -> bool {
            let z = truth[i];
            let (u, v) = (i % w, i / w);
            let mut neighbours = [None; 4];
            if u > 0 {
                neighbours[0] = Some(i - 1);
            }
            if u + 1 < w {
                neighbours[1] = Some(i + 1);
            }
            if v > 0 {
                neighbours[2] = Some(i - w);
            }
            if v + 1 < h {
                neighbours[3] = Some(i + w);
            }
            neighbours
                .iter()
                .flatten()
                .any(|&j| truth[j] <= 0.0 || (truth[j] - z).abs() > c.edge_threshold_rel * z)
        };
        for (i, &z) in truth.iter().enumerate() {
            if z <= 0.0 {
                continue;
            }
            // Fixed number of draws per valid pixel, so streams stay aligned across configs.
            let u_edge: f32 = rng.random();
            let u_drop: f32 = rng.random();
            let n: f32 = rng.sample(StandardNormal);
            if z < c.min_range_m || z > c.max_range_m {
                frame.depth_m[i] = 0.0;
                continue;
            }
            if (c.edge_dropout_prob > 0.0 && u_edge < c.edge_dropout_prob && is_edge(i))
                || u_drop < c.dropout_prob
            {
                frame.depth_m[i] = 0.0;
                continue;
            }
            let mut noisy = z + c.sigma_m(z) * n;
            if c.quantization_m > 0.0 {
                noisy = (noisy / c.quantization_m).round() * c.quantization_m;
            }
            frame.depth_m[i] = if noisy > 0.0 { noisy } else { 0.0 };
        }
    }

    fn report_pose(&mut self, truth: &Affine3A, rng: &mut ChaCha8Rng) -> Affine3A {
        let p = self.config.pose;
        let mut normal3 = |s: f32| -> Vec3 {
            Vec3::new(
                rng.sample::<f32, _>(StandardNormal),
                rng.sample::<f32, _>(StandardNormal),
                rng.sample::<f32, _>(StandardNormal),
            ) * s
        };
        let jitter_t = normal3(p.translation_sigma_m);
        let jitter_r = normal3(p.rotation_sigma_deg.to_radians());
        let drift = normal3(1.0);
        self.drift_translation += Vec3::new(drift.x, drift.y, 0.0) * p.drift_translation_m;
        self.drift_yaw_rad += drift.z * p.drift_yaw_deg.to_radians();
        let rotation = Mat3::from_rotation_z(self.drift_yaw_rad)
            * Mat3::from_quat(Quat::from_scaled_axis(jitter_r))
            * Mat3::from(truth.matrix3);
        let position = Vec3::from(truth.translation) + self.drift_translation + jitter_t;
        Affine3A::from_mat3_translation(rotation, position)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flat_frame(w: u32, h: u32, z: f32) -> Frame {
        let n = (w * h) as usize;
        Frame {
            width: w,
            height: h,
            depth_m: vec![z; n],
            rgb: vec![[1, 2, 3]; n],
            instance_id: vec![4; n],
            normals: None,
        }
    }

    fn stats(v: &[f64]) -> (f64, f64) {
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
        (mean, var.sqrt())
    }

    #[test]
    fn depth_noise_statistics_match_config() {
        let mut cfg = NoiseConfig::realsense();
        cfg.depth.dropout_prob = 0.0;
        cfg.depth.edge_dropout_prob = 0.0;
        for z in [1.0f32, 2.0, 2.9] {
            let mut model = NoiseModel::new(cfg).unwrap();
            let mut f = flat_frame(300, 200, z);
            model.apply(&mut f, &Affine3A::IDENTITY);
            let err: Vec<f64> = f.depth_m.iter().map(|&d| f64::from(d - z)).collect();
            let (mean, sd) = stats(&err);
            let want = f64::from(cfg.depth.sigma_m(z));
            // 60000 samples: the sample sd is within ~0.3 % (1 sigma) of the true one; allow 2 %.
            assert!((sd / want - 1.0).abs() < 0.02, "z {z}: sd {sd} vs {want}");
            assert!(
                mean.abs() < 4.0 * want / (err.len() as f64).sqrt(),
                "mean {mean}"
            );
            // Quantised to 1 mm.
            for &d in &f.depth_m {
                let mm = f64::from(d) * 1000.0;
                assert!((mm - mm.round()).abs() < 1e-3 * mm.max(1.0), "{d}");
            }
        }
        // 1.5-2 % at 2 m, as documented.
        let rel = cfg.depth.sigma_m(2.0) / 2.0;
        assert!((0.015..=0.02).contains(&rel), "{rel}");
    }

    #[test]
    fn range_and_dropout() {
        let cfg = NoiseConfig::realsense().with_seed(3);
        let mut model = NoiseModel::new(cfg).unwrap();
        let mut far = flat_frame(50, 50, 3.2);
        model.apply(&mut far, &Affine3A::IDENTITY);
        assert!(far.depth_m.iter().all(|&d| d == 0.0));
        let mut near = flat_frame(50, 50, 0.25);
        model.apply(&mut near, &Affine3A::IDENTITY);
        assert!(near.depth_m.iter().all(|&d| d == 0.0));
        assert_eq!(near.instance_id[0], 4);
        // Random dropout away from edges: interior pixels of a flat frame.
        let mut f = flat_frame(400, 400, 1.5);
        model.apply(&mut f, &Affine3A::IDENTITY);
        let interior: Vec<usize> = (0..f.depth_m.len())
            .filter(|&i| {
                let (u, v) = (i % 400, i / 400);
                u > 0 && v > 0 && u < 399 && v < 399
            })
            .collect();
        let dropped = interior.iter().filter(|&&i| f.depth_m[i] == 0.0).count() as f64;
        let rate = dropped / interior.len() as f64;
        // p = 0.01, n ~ 158k: sd of the rate ~ 0.00025.
        assert!((rate - 0.01).abs() < 0.0015, "{rate}");
        // A depth edge: left half at 1 m, right half at 2 m.
        let mut e = flat_frame(200, 100, 1.0);
        for i in 0..e.depth_m.len() {
            if i % 200 >= 100 {
                e.depth_m[i] = 2.0;
            }
        }
        model.apply(&mut e, &Affine3A::IDENTITY);
        let edge_cols = [99usize, 100];
        let edge_drop = (0..100)
            .flat_map(|v| edge_cols.map(|u| v * 200 + u))
            .filter(|&i| e.depth_m[i] == 0.0)
            .count() as f64
            / 200.0;
        // Edge dropout 0.5 plus random 0.01 (of the survivors): ~0.505, sd ~0.035.
        assert!((edge_drop - 0.505).abs() < 0.12, "{edge_drop}");
    }

    #[test]
    fn pose_noise_statistics_and_determinism() {
        let cfg = NoiseConfig::realsense_bad_pose().with_seed(9);
        let truth =
            Affine3A::from_mat3_translation(Mat3::from_rotation_z(0.7), Vec3::new(1.0, 2.0, 1.3));
        let mut no_drift = cfg;
        no_drift.pose.drift_translation_m = 0.0;
        no_drift.pose.drift_yaw_deg = 0.0;
        let mut model = NoiseModel::new(no_drift).unwrap();
        let mut dx = Vec::new();
        let mut ang = Vec::new();
        for _ in 0..4000 {
            let mut f = flat_frame(1, 1, 1.0);
            let rep = model.apply(&mut f, &truth);
            dx.push(f64::from(rep.translation.x - truth.translation.x));
            let q = Quat::from_mat3(&Mat3::from(rep.matrix3 * truth.matrix3.transpose()));
            let (axis, angle) = q.to_axis_angle();
            ang.push(f64::from((axis * angle).z).to_degrees());
        }
        let (m, sd) = stats(&dx);
        assert!(
            (sd / 0.05 - 1.0).abs() < 0.05 && m.abs() < 0.004,
            "{m} {sd}"
        );
        let (m, sd) = stats(&ang);
        assert!((sd / 2.0 - 1.0).abs() < 0.05 && m.abs() < 0.15, "{m} {sd}");
        // Drift: after n frames the yaw drift has sd sqrt(n) * step.
        let mut finals = Vec::new();
        for seed in 0..300 {
            let mut c = cfg.with_seed(seed);
            c.pose.translation_sigma_m = 0.0;
            c.pose.rotation_sigma_deg = 0.0;
            let mut m = NoiseModel::new(c).unwrap();
            let mut rep = truth;
            for _ in 0..25 {
                rep = m.apply(&mut flat_frame(1, 1, 1.0), &truth);
            }
            finals.push(f64::from(rep.translation.y - truth.translation.y));
        }
        let (_, sd) = stats(&finals);
        assert!((sd / (0.005 * 5.0) - 1.0).abs() < 0.15, "drift sd {sd}");
        // Same seed, same output.
        let run = || {
            let mut m = NoiseModel::new(cfg).unwrap();
            let mut f = flat_frame(20, 20, 1.7);
            let p = m.apply(&mut f, &truth);
            (f, p)
        };
        assert_eq!(run(), run());
    }

    #[test]
    fn none_is_exact_and_bad_configs_are_rejected() {
        let mut model = NoiseModel::new(NoiseConfig::none()).unwrap();
        let mut f = flat_frame(10, 10, 7.3);
        let before = f.clone();
        let truth = Affine3A::from_translation(Vec3::new(1.0, 2.0, 3.0));
        let rep = model.apply(&mut f, &truth);
        assert_eq!(f, before);
        assert_eq!(rep, truth);
        let mut bad = NoiseConfig::realsense();
        bad.depth.dropout_prob = 1.5;
        assert!(NoiseModel::new(bad).is_err());
        let mut bad = NoiseConfig::realsense();
        bad.depth.max_range_m = 0.1;
        assert!(NoiseModel::new(bad).is_err());
        assert!(NoiseConfig::preset("fancy").is_err());
        let json = serde_json::to_string(&NoiseConfig::realsense_bad_pose()).unwrap();
        let back: NoiseConfig = serde_json::from_str(&json).unwrap();
        assert_eq!(back, NoiseConfig::realsense_bad_pose());
        // Partial configs fill in documented defaults.
        let partial: NoiseConfig =
            serde_json::from_str(r#"{"seed": 5, "depth": {"k_per_m": 0.01}}"#).unwrap();
        assert_eq!(partial.depth.sigma0_m, 0.002);
        assert_eq!(partial.seed, 5);
    }
}
