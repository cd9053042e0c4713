//! [`OnlineMapConfig`], [`ExplorerConfig`] and [`MappingAgentConfig`]: every knob of the
//! online map and of the language-driven explorer, serde with documented defaults.

use serde::{Deserialize, Serialize};

use crate::map::{EncodingConfig, MapConfig, SdfTargetSource};

use super::{AgentError, ExploredConfig};

/// The USA-Net network settings of an online map: the library's defaults with a smaller
/// batch and hash table, so that a few optimizer steps fit beside each env step on two
/// cores (a 2^15-row table, 1,024 ray samples of which 256 contrastive, 4 frames a batch,
/// 1,024 points a frame, constant learning rate 3e-3, targets from the replay's fused cloud).
pub fn online_map_network() -> MapConfig {
    MapConfig {
        encoding: EncodingConfig::HashGrid {
            levels: 12,
            features_per_level: 2,
            log2_table_size: 15,
            coarsest_cell_m: 1.0,
            finest_cell_m: 0.04,
        },
        hidden_width: 64,
        layers: 2,
        samples_per_batch: 1024,
        contrastive_samples: 256,
        frames_per_batch: 4,
        points_per_frame: 1024,
        global_points_per_frame: 512,
        sdf_target: SdfTargetSource::Global,
        final_lr_fraction: 1.0,
        ..MapConfig::default()
    }
}

/// How the online map learns from the robot's frames. Defaults in brackets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OnlineMapConfig {
    /// The network and its training ([`online_map_network`]); `map.seed` seeds the weights
    /// and the batches, `map.steps` is not used (training never ends).
    pub map: MapConfig,
    /// Frames kept in the replay [32]. When full, the frame whose camera is nearest another
    /// frame's (position, and heading at 1 m per radian) leaves: the replay keeps the views
    /// spread over what was explored instead of only the latest.
    pub replay_frames: usize,
    /// Optimizer steps after each observed frame [2]: the training budget per env step.
    pub train_steps_per_frame: usize,
    /// Every `pixel_stride`-th pixel of every `pixel_stride`-th row is back-projected [2].
    pub pixel_stride: usize,
    /// The `estimated` SDF-bias correction is measured again on the replay every this many
    /// frames [16] (and on the first): a measurement costs tens of milliseconds.
    pub bias_every_frames: u64,
    /// The carved floor plan ([`ExploredConfig`]).
    pub explored: ExploredConfig,
}

impl Default for OnlineMapConfig {
    fn default() -> Self {
        Self {
            map: online_map_network(),
            replay_frames: 32,
            train_steps_per_frame: 2,
            pixel_stride: 2,
            bias_every_frames: 16,
            explored: ExploredConfig::default(),
        }
    }
}

impl OnlineMapConfig {
    /// Checks every field (the network's through [`MapConfig::validate`]).
    ///
    /// # Errors
    /// [`AgentError::InvalidConfig`] naming the field, or the map's
    /// [`crate::map::MapError::InvalidConfig`].
    pub fn validate(&self) -> Result<(), AgentError> {
        self.map.validate()?;
        if self.replay_frames < 2 {
            return Err(AgentError::config(
                "map.replay_frames",
                format!("expected at least 2 frames, found {}", self.replay_frames),
            ));
        }
        if self.bias_every_frames == 0 {
            return Err(AgentError::config(
                "map.bias_every_frames",
                "expected at least 1 frame, found 0",
            ));
        }
        if self.pixel_stride == 0 {
            return Err(AgentError::config(
                "map.pixel_stride",
                "expected at least 1, found 0",
            ));
        }
        self.explored.validate()
    }
}

/// How the agent explores and when it believes it found the goal. Defaults in brackets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExplorerConfig {
    /// Distance kept between the robot's centre and every occupied or unknown cell, metres
    /// [0.38: the Stretch collider's 0.28 m radius, a 5 cm cell's half diagonal and 6 cm to
    /// spare].
    pub clearance_m: f32,
    /// Turns in place before the first move (a look around) [12: a full turn at 30 degrees].
    pub initial_turns: u32,
    /// Surface cells the map must classify as the goal before the agent goes there [6].
    pub goal_min_cells: usize,
    /// A surface cell is the goal's when its predicted embedding's best match among the
    /// map's targets is a goal target and its cosine similarity to it is at least this [0:
    /// the contrastive loss ranks targets, it does not drive cosines to 1; measured best
    /// similarities run at 0.1-0.2 after a few hundred steps].
    pub goal_min_similarity: f32,
    /// Stop when the robot's centre is this close to a goal cell, metres [0.8; the task's
    /// success distance is measured to the object's surface].
    pub stop_distance_m: f32,
    /// Metres of path a frontier's goal similarity of 1 is worth when frontiers are scored
    /// (VLFM's value map) [4].
    pub frontier_similarity_weight_m: f32,
    /// Radius around a frontier within which surface cells lend it their goal similarity,
    /// metres [1.5].
    pub frontier_similarity_radius_m: f32,
    /// The map is classified again every this many steps [4].
    pub classify_every_steps: u32,
    /// A classification queries at most this many surface cells [3000]: every k-th of the
    /// surfaces in the robot's band within two thirds of it, of the floor-level surfaces
    /// (rugs) and of those above the robot (wall cabinets) within a sixth each.
    pub classify_max_points: usize,
}

impl Default for ExplorerConfig {
    fn default() -> Self {
        Self {
            clearance_m: 0.38,
            initial_turns: 12,
            goal_min_cells: 6,
            goal_min_similarity: 0.0,
            stop_distance_m: 0.8,
            frontier_similarity_weight_m: 4.0,
            frontier_similarity_radius_m: 1.5,
            classify_every_steps: 4,
            classify_max_points: 3000,
        }
    }
}

impl ExplorerConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// [`AgentError::InvalidConfig`] naming the field.
    pub fn validate(&self) -> Result<(), AgentError> {
        for (name, v) in [
            ("explorer.clearance_m", self.clearance_m),
            ("explorer.stop_distance_m", self.stop_distance_m),
            (
                "explorer.frontier_similarity_radius_m",
                self.frontier_similarity_radius_m,
            ),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(AgentError::config(
                    name,
                    format!("expected a positive distance in metres, found {v}"),
                ));
            }
        }
        if !(self.frontier_similarity_weight_m.is_finite()
            && self.frontier_similarity_weight_m >= 0.0)
        {
            return Err(AgentError::config(
                "explorer.frontier_similarity_weight_m",
                format!(
                    "expected a number >= 0, found {}",
                    self.frontier_similarity_weight_m
                ),
            ));
        }
        if !(-1.0..=1.0).contains(&self.goal_min_similarity) {
            return Err(AgentError::config(
                "explorer.goal_min_similarity",
                format!(
                    "expected a cosine similarity in [-1, 1], found {}",
                    self.goal_min_similarity
                ),
            ));
        }
        if self.goal_min_cells == 0 {
            return Err(AgentError::config(
                "explorer.goal_min_cells",
                "expected at least 1 cell, found 0",
            ));
        }
        if self.classify_max_points == 0 {
            return Err(AgentError::config(
                "explorer.classify_max_points",
                "expected at least 1 point, found 0",
            ));
        }
        if self.classify_every_steps == 0 {
            return Err(AgentError::config(
                "explorer.classify_every_steps",
                "expected at least 1 step, found 0",
            ));
        }
        Ok(())
    }
}

/// The mapping agent: its online map and its explorer.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MappingAgentConfig {
    /// The online map.
    pub map: OnlineMapConfig,
    /// The explorer.
    pub explorer: ExplorerConfig,
}

impl MappingAgentConfig {
    /// The defaults with the network and batches seeded by `seed`.
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.map.map.seed = seed;
        self
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`AgentError::InvalidConfig`] naming the field.
    pub fn validate(&self) -> Result<(), AgentError> {
        self.map.validate()?;
        self.explorer.validate()
    }
}
