//! [`Observation`] and [`StepInfo`].

use serde::{Deserialize, Serialize};

/// What the robot observes after a reset or a step.
///
/// # Shapes
/// `rgb`: `height * width * 3` bytes, row-major (rows top to bottom), RGB.
/// `depth_m`: `height * width` metres along the optical axis, clipped to
/// `sensor.max_depth_m`; `0` = invalid (no hit, closer than `sensor.min_depth_m`, dropped by
/// noise). Never inf or NaN.
/// `pose`: `[x_m, y_m, yaw_rad]`, the reported pose (world frame, Z-up): the true pose with
/// the spec's pose noise (`sensor.noise`; the true pose is in [`StepInfo::true_pose`]).
/// `goal_embedding`: the encoder's dimension.
/// `semantic`, `class_id` (when the spec's `sensor.semantic` / `sensor.class` is on):
/// `height * width` instance ids / category ids ([`super::ClassTable`]) of the object seen,
/// 0 = nothing (no hit, or a pixel dropped by noise).
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct Observation {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// RGB bytes, `H x W x 3`.
    pub rgb: Vec<u8>,
    /// Depth, metres, `H x W`.
    pub depth_m: Vec<f32>,
    /// `[x_m, y_m, yaw_rad]`, the reported (noisy) pose.
    pub pose: [f32; 3],
    /// The goal text's embedding.
    pub goal_embedding: Vec<f32>,
    /// Instance ids, `H x W` (spec field `sensor.semantic`).
    pub semantic: Option<Vec<u32>>,
    /// Category ids, `H x W` (spec field `sensor.class`).
    pub class_id: Option<Vec<u32>>,
}

/// Per-step information (no wall-clock values: steps are deterministic).
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct StepInfo {
    /// The goal text.
    pub goal_text: String,
    /// The goal class (label; `a|b` when a text names several).
    pub goal_label: String,
    /// Geodesic distance from the robot to the goal region, metres; `None` if unreachable.
    pub geodesic_distance_m: Option<f32>,
    /// Geodesic distance at the start of the episode, metres (the shortest path length `l`
    /// of SPL).
    pub start_geodesic_m: f32,
    /// Distance from the robot to the goal object's surface, metres.
    pub distance_to_goal_m: f32,
    /// Steps so far in which the robot touched something.
    pub collisions: u32,
    /// Contacts so far (every contact the controller reported).
    pub contacts: u32,
    /// Contacts in this step.
    pub step_contacts: u32,
    /// Whether the episode ended with a successful stop.
    pub success: bool,
    /// SPL so far ([`super::spl`]: 0 until a successful stop).
    pub spl: f32,
    /// Soft SPL so far ([`super::soft_spl`]: geodesic progress over path efficiency).
    pub soft_spl: f32,
    /// Steps taken in the episode.
    pub episode_step: u32,
    /// Length of the path driven so far, metres (`p` of SPL).
    pub path_length_m: f32,
    /// Simulated time driven so far, seconds (see [`super::MotionOutcome::duration_s`]).
    pub sim_time_s: f32,
    /// The true robot pose `[x_m, y_m, yaw_rad]`.
    pub true_pose: [f32; 3],
    /// The reported (noisy) pose `[x_m, y_m, yaw_rad]`, as in the observation.
    pub reported_pose: [f32; 3],
    /// The scene: a generated house's name (`apartment-val-7`), a dataset scene's name or a
    /// scene file's path.
    pub scene_id: String,
    /// The house split (`train`, `val`, `test`) of a generated house; empty otherwise.
    pub split: String,
}
