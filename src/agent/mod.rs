//! The agent that maps as it goes: a USA-Net map built online from the robot's own frames,
//! and a language-driven explorer on it.
//!
//! Entry points:
//! - [`OnlineMapper`]: frames in ([`frame_from_depth`]: depth with the reported pose, the class
//!   sensor as the detector), a bounded [`FrameReplay`], a fixed number of optimizer steps per
//!   frame, the carved [`ExploredGrid`]; queries of the SDF and the semantics.
//! - [`MappingAgent`]: goes to where the map locates the goal text, else to the frontier the
//!   map scores best; stops within the success distance.
//! - [`rollout_mapping`]: episodes of the agent in an env, with the map's quality at each
//!   episode's end ([`MapQuality`]).
//! - [`map_picture`]: a top view of the map growing ([`rollout_mapping_with_pictures`]).
//! - [`MappingAgentConfig`]: every knob, serde with documented defaults.

mod config;
mod error;
mod explored;
mod explorer;
mod online_map;
mod picture;
mod replay;
mod rollout;

pub use self::config::{ExplorerConfig, MappingAgentConfig, OnlineMapConfig, online_map_network};
pub use self::error::AgentError;
pub use self::explored::{CellState, ExploredConfig, ExploredGrid};
pub use self::explorer::{AgentPhase, AgentStep, AgentTimings, MappingAgent, discrete_follow};
pub use self::online_map::{OnlineMapper, PointClass, frame_from_depth};
pub use self::picture::map_picture;
pub use self::replay::FrameReplay;
pub use self::rollout::{
    MapQuality, MappingEpisode, MappingReport, Pictures, map_quality, rollout_mapping,
    rollout_mapping_with_pictures,
};
