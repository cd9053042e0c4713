//! [`DemoConfig`]: every setting of the demo pipeline, with a default run (under 10 minutes on
//! a 2-core CPU) and a `quick` one (about 1-2 minutes, for CI).

use serde::{Deserialize, Serialize};

use crate::embed::EncoderConfig;
use crate::eval::HarnessConfig;
use crate::eval::MapEvalConfig;
use crate::map::MapConfig;
use crate::sensor::CaptureConfig;

use super::DemoError;

/// The SDF-bias curve of the report (the paper's Figure: expected SDF underestimate against the
/// number of noisy points near a location). Defaults in brackets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BiasCurveConfig {
    /// Typical depth at which the capture observes surfaces, metres [2]: sets the noise level.
    pub typical_depth_m: f64,
    /// Surface density of the fused cloud, points per square metre [10000].
    pub points_per_m2: f64,
    /// True distance of the query point from the surface, metres [1].
    pub distance_m: f64,
    /// Largest number of points on the curve [10000].
    pub max_points: u64,
}

impl Default for BiasCurveConfig {
    fn default() -> Self {
        Self {
            typical_depth_m: 2.0,
            points_per_m2: 10000.0,
            distance_m: 1.0,
            max_points: 10000,
        }
    }
}

/// The expert rollout in the environment. Defaults in brackets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RolloutSettings {
    /// Environment id from `envs/*.toml` ["LangNav-v0"]; its scene is replaced by the demo's.
    pub env_id: String,
    /// Episodes [10].
    pub episodes: usize,
    /// Seed of episode 0 [0].
    pub seed: u64,
}

impl Default for RolloutSettings {
    fn default() -> Self {
        Self {
            env_id: "LangNav-v0".into(),
            episodes: 10,
            seed: 0,
        }
    }
}

/// The demo's planner evaluation: the harness's defaults with fewer pairs (30) and one start per
/// query, so that it fits the demo's time budget.
pub fn demo_harness_config() -> HarnessConfig {
    HarnessConfig {
        pairs: 30,
        starts_per_query: 1,
        ..HarnessConfig::default()
    }
}

/// Everything the demo does, stage by stage. Defaults in brackets; [`DemoConfig::quick`] is the
/// shortened run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DemoConfig {
    /// The noisy RGB-D scan [240 frames at 160x120, pitch -20 degrees, noise preset `realsense`].
    pub capture: CaptureConfig,
    /// The USA-Net map and its training [MapConfig defaults (hash-grid encoding, 3000 steps,
    /// about 4-5 minutes on 2 cores), no intermediate checkpoints].
    pub map: MapConfig,
    /// The map's evaluation against the exact scene [MapEvalConfig defaults].
    pub map_eval: MapEvalConfig,
    /// The text encoder [MiniLM, fetched when missing].
    pub encoder: EncoderConfig,
    /// Fall back to the hashed n-gram encoder when MiniLM cannot be loaded or fetched [true];
    /// the report says so.
    pub allow_encoder_fallback: bool,
    /// The SDF-bias curve.
    pub bias: BiasCurveConfig,
    /// Queries of the similarity heat maps and of the paths in the top view
    /// ["sofa", "refrigerator", "bed", "toilet"].
    pub queries: Vec<String>,
    /// Cell size of the pictures (top view, SDF slice, heat maps), metres [0.05].
    pub picture_cell_m: f32,
    /// Height of the SDF slice and heat maps above the floor, metres [0.5].
    pub slice_height_m: f32,
    /// The planner evaluation (the paper's Tables I and II, collisions, success, SPL)
    /// [[`demo_harness_config`]].
    pub planners: HarnessConfig,
    /// The expert rollout.
    pub rollout: RolloutSettings,
}

impl Default for DemoConfig {
    fn default() -> Self {
        Self {
            capture: CaptureConfig {
                frames: 240,
                width: 160,
                height: 120,
                pitch_deg: -20.0,
                ..CaptureConfig::default()
            },
            map: MapConfig {
                checkpoint_every: 0,
                ..MapConfig::default()
            },
            map_eval: MapEvalConfig::default(),
            encoder: EncoderConfig::default(),
            allow_encoder_fallback: true,
            bias: BiasCurveConfig::default(),
            queries: ["sofa", "refrigerator", "bed", "toilet"]
                .map(String::from)
                .to_vec(),
            picture_cell_m: 0.05,
            slice_height_m: 0.5,
            planners: demo_harness_config(),
            rollout: RolloutSettings::default(),
        }
    }
}

impl DemoConfig {
    /// The shortened run (`usanet demo --quick`, CI): fewer, smaller frames, a narrower
    /// network trained for fewer steps, fewer evaluation samples, pairs and episodes.
    pub fn quick() -> Self {
        let d = Self::default();
        Self {
            capture: CaptureConfig {
                frames: 80,
                width: 96,
                height: 72,
                ..d.capture
            },
            map: MapConfig {
                steps: 300,
                hidden_width: 128,
                samples_per_batch: 2048,
                contrastive_samples: 256,
                frames_per_batch: 8,
                points_per_frame: 2048,
                ..d.map
            },
            map_eval: MapEvalConfig {
                sdf_samples: 5000,
                surface_samples: 500,
                ..d.map_eval
            },
            queries: ["sofa", "refrigerator"].map(String::from).to_vec(),
            picture_cell_m: 0.1,
            planners: HarnessConfig {
                pairs: 8,
                grid_cells_m: vec![0.1, 0.2],
                ..demo_harness_config()
            },
            rollout: RolloutSettings {
                episodes: 3,
                ..d.rollout
            },
            ..d
        }
    }

    /// Reads a config from a JSON file (missing fields take their defaults).
    ///
    /// # Errors
    /// [`DemoError::Io`] / [`DemoError::Json`] naming the file, or an invalid field.
    pub fn from_file(path: &std::path::Path) -> Result<Self, DemoError> {
        let text = std::fs::read_to_string(path).map_err(DemoError::io(path))?;
        let c: Self = serde_json::from_str(&text).map_err(|e| DemoError::Json {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        c.validate()?;
        Ok(c)
    }

    /// Checks the demo's own fields (the stage configs are checked by their stages, whose
    /// failure the report records).
    ///
    /// # Errors
    /// [`DemoError::InvalidConfig`] naming the first bad field.
    pub fn validate(&self) -> Result<(), DemoError> {
        if !(self.picture_cell_m.is_finite() && self.picture_cell_m > 0.0) {
            return Err(DemoError::InvalidConfig {
                field: "picture_cell_m",
                message: format!("must be finite and > 0, found {}", self.picture_cell_m),
            });
        }
        if !self.slice_height_m.is_finite() {
            return Err(DemoError::InvalidConfig {
                field: "slice_height_m",
                message: format!("must be finite, found {}", self.slice_height_m),
            });
        }
        if let Some(i) = self.queries.iter().position(|q| q.trim().is_empty()) {
            return Err(DemoError::InvalidConfig {
                field: "queries",
                message: format!("query {i} is empty"),
            });
        }
        let b = &self.bias;
        let valid = b.typical_depth_m.is_finite()
            && b.typical_depth_m > 0.0
            && b.points_per_m2.is_finite()
            && b.points_per_m2 >= 0.0
            && b.distance_m.is_finite()
            && b.distance_m >= 0.0
            && b.max_points > 0;
        if !valid {
            return Err(DemoError::InvalidConfig {
                field: "bias",
                message: format!(
                    "typical_depth_m > 0, points_per_m2 >= 0, distance_m >= 0 and \
                     max_points >= 1 expected, found {b:?}"
                ),
            });
        }
        self.planners
            .validate()
            .map_err(|e| DemoError::InvalidConfig {
                field: "planners",
                message: e.to_string(),
            })?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_and_round_trip() {
        for c in [DemoConfig::default(), DemoConfig::quick()] {
            c.validate().unwrap();
            c.map.validate().unwrap();
            let j = serde_json::to_string(&c).unwrap();
            assert_eq!(serde_json::from_str::<DemoConfig>(&j).unwrap(), c);
        }
        assert!(DemoConfig::quick().map.steps < DemoConfig::default().map.steps);
    }

    #[test]
    fn bad_fields_are_named() {
        let c = DemoConfig {
            queries: vec!["sofa".into(), " ".into()],
            ..DemoConfig::default()
        };
        assert!(matches!(
            c.validate(),
            Err(DemoError::InvalidConfig {
                field: "queries",
                ..
            })
        ));
        let c = DemoConfig {
            picture_cell_m: 0.0,
            ..DemoConfig::default()
        };
        assert!(matches!(
            c.validate(),
            Err(DemoError::InvalidConfig {
                field: "picture_cell_m",
                ..
            })
        ));
    }
}
