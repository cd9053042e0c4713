//! # usanet
//!
//! A simulator and gym environment for language-goal robot navigation built around USA-Net
//! (Bolte et al., "Unified Semantic and Affordance Representations for Robot Memory").
//!
//! The pipeline, one module per stage (each depends only on the ones before it):
//! [`scene`] (formats, generator, ground truth) → [`physics`] (rapier world, robot) →
//! [`grid`] (2-D grids, A*) → [`sensor`] (renderer, noise, capture, occupancy) → …
//!
//! World convention everywhere: **Z-up, right-handed, metres, radians**.
#![warn(missing_docs)]

pub mod agent;
pub mod demo;
pub mod embed;
pub mod env;
pub mod error;
pub mod eval;
pub mod grid;
pub mod import;
pub mod language;
pub mod map;
pub mod math;
pub mod physics;
pub mod plan;
pub mod progress;
pub mod scene;
pub mod sensor;
pub mod store;
pub mod viz;

pub use error::{Error, Result};
