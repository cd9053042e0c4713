//! [`DemoReport`]: everything the demo measured, serialised as `report.json` (keys as the field
//! names) and laid out by the report writer as `report.md` and `report.html`.

use serde::{Deserialize, Serialize};

use crate::env::RolloutReport;
use crate::eval::{MapEvalReport, PlannerRow};
use crate::sensor::NoiseConfig;

use crate::embed::EncoderSummary;

use super::{DemoConfig, Stage, StageRecord};

/// The scene the demo ran on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneSummary {
    /// The path given (or the shipped default's).
    pub source: String,
    /// Scene name inside a dataset config, if any.
    pub name: Option<String>,
    /// Number of objects.
    pub objects: usize,
    /// Number of triangles.
    pub triangles: usize,
    /// Distinct labels, sorted.
    pub labels: Vec<String>,
    /// Content hash (cache key) of the scene.
    pub key: String,
}

/// The captured scan.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaptureSummary {
    /// Frames.
    pub frames: usize,
    /// Valid (back-projected) points over all frames.
    pub points: usize,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// The noise model.
    pub noise: NoiseConfig,
    /// Reused from the cache.
    pub cached: bool,
    /// Cache key.
    pub key: String,
    /// The dataset folder (RGB, depth and semantic PNGs, `manifest.json`, `frames.jsonl`).
    pub dir: String,
}

/// The SDF-bias curve of the capture's noise (the paper's bias model).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BiasSummary {
    /// Combined point noise `sigma_C`, metres.
    pub sigma_c_m: f64,
    /// Depth part, metres.
    pub sigma_d_m: f64,
    /// Pose part, metres.
    pub sigma_p_m: f64,
    /// Effective points at one location for the configured density.
    pub points: u64,
    /// True distance of the curve's query point, metres.
    pub distance_m: f64,
    /// Expected underestimate at `distance_m` with `points` points: the correction, metres.
    pub correction_m: f64,
    /// `(points, expected underestimate in metres)` along the curve.
    pub curve: Vec<[f64; 2]>,
}

/// The map's training.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainingSummary {
    /// Steps of the map.
    pub steps: u64,
    /// Training time of this run, seconds (0 when cached).
    pub seconds: f64,
    /// Steps per second of this run (`None` when cached).
    pub steps_per_s: Option<f64>,
    /// Loss of the last step.
    pub final_loss: Option<f32>,
    /// Encoding, width and depth, e.g. "positional(6) 4x256".
    pub network: String,
    /// Reused from the cache.
    pub cached: bool,
    /// Cache key.
    pub key: String,
    /// The checkpoint folder (`usanet map eval DIR --scene ...` reads it).
    pub dir: String,
}

/// A path the demo planned on the trained map to a query (the top view draws them).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PathSummary {
    /// The text goal.
    pub query: String,
    /// Planner and map, e.g. "grid 10 cm on the USA-Net map".
    pub planner: String,
    /// Start (x, y), metres.
    pub start: [f32; 2],
    /// The goal the planner chose, metres.
    pub goal: [f32; 2],
    /// Path length, metres.
    pub length_m: f32,
    /// Waypoints (x, y) from the start to the goal, metres.
    pub waypoints: Vec<[f32; 2]>,
    /// Exact distance from the goal to the nearest object whose label is the query (`None` when
    /// no object has that label).
    pub goal_to_label_m: Option<f32>,
    /// The goal is within 1 m of such an object (the ObjectNav criterion).
    pub success: bool,
    /// The robot's collider swept along the path through the true scene touches nothing.
    pub collision_free: bool,
}

/// A picture of the report.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Picture {
    /// File name inside the report folder.
    pub file: String,
    /// Title.
    pub title: String,
    /// What it shows.
    pub caption: String,
}

/// Where the cache is.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CacheSummary {
    /// Cache folder.
    pub dir: String,
    /// Whether earlier entries are reused (`false` with `--no-cache`).
    pub reuse: bool,
}

/// The whole report.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DemoReport {
    /// `CARGO_PKG_VERSION` of the usanet that wrote it.
    pub usanet_version: String,
    /// `default`, `quick` or `custom`.
    pub profile: String,
    /// Wall time of the whole run, seconds.
    pub total_seconds: f64,
    /// Threads of the rayon pool.
    pub threads: usize,
    /// The cache.
    pub cache: CacheSummary,
    /// Every stage, in order, with its outcome and time.
    pub stages: Vec<StageRecord>,
    /// The scene (`None` when it could not be loaded).
    pub scene: Option<SceneSummary>,
    /// The text encoder.
    pub encoder: Option<EncoderSummary>,
    /// The scan.
    pub capture: Option<CaptureSummary>,
    /// The SDF-bias curve.
    pub bias: Option<BiasSummary>,
    /// The map's training.
    pub training: Option<TrainingSummary>,
    /// The map against the exact scene (`usanet map eval`'s metrics).
    pub map_eval: Option<MapEvalReport>,
    /// Paths to the queries on the trained map.
    pub paths: Vec<PathSummary>,
    /// The planner evaluation harness's results (Tables I and II, collisions, success, SPL).
    pub planners: Option<PlannerEvalSummary>,
    /// The expert rollouts (success, SPL, collision rate, episodes).
    pub rollout: Option<RolloutSummary>,
    /// Pictures written next to the report.
    pub pictures: Vec<Picture>,
    /// The config the demo ran with.
    pub config: DemoConfig,
}

impl DemoReport {
    /// The record of stage `name`.
    pub fn stage(&self, name: Stage) -> Option<&StageRecord> {
        self.stages.iter().find(|s| s.name == name)
    }
}

/// The planner evaluation: the harness's per-planner rows and its Markdown tables (the raw
/// per-pair records are in `planners/report.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlannerEvalSummary {
    /// The scene's name in the harness report.
    pub scene: String,
    /// Free cells of the evaluation grid.
    pub free_cells: usize,
    /// One row per planner (Tables I and II, collisions, success, SPL, timings).
    pub planners: Vec<PlannerRow>,
    /// The fraction of the truly free area the first grid planner's grid blocks (`None`
    /// without a grid planner).
    pub free_space_closed: Option<f64>,
    /// The fraction of the truly blocked area it calls free.
    pub free_space_opened: Option<f64>,
    /// The harness's own Markdown tables.
    pub markdown: String,
}

/// The expert rollouts: planning on the demo's map (when it was trained) and on the exact
/// scene (the oracle).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RolloutSummary {
    /// On the map.
    pub map: Option<RolloutReport>,
    /// On the exact scene.
    pub oracle: RolloutReport,
}
