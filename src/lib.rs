//! # usanet
//!
//! A simulator and gym environment for language-goal robot navigation built around USA-Net
//! (Bolte et al., "Unified Semantic and Affordance Representations for Robot Memory").
//!
//! The pipeline, one module per stage (each depends only on the ones before it):
//! [`scene`] (formats, generator, ground truth) → [`physics`] (rapier world, robot) → …
//!
//! World convention everywhere: **Z-up, right-handed, metres, radians**.
#![warn(missing_docs)]

pub mod embed;
pub mod error;
pub mod grid;
pub mod math;
pub mod physics;
pub mod scene;
pub mod sensor;

/// Scanning trajectories (moves into `sensor` when the sensor module lands).
#[path = "sensor/trajectory.rs"]
pub mod trajectory;

/// The point-cloud occupancy baseline (moves into `sensor` when the sensor module lands).
#[path = "sensor/occupancy.rs"]
pub mod occupancy;

pub use error::{Error, Result};
