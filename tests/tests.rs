//! Integration tests, compiled as one binary: one module per area.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod agent;
mod cli;
mod common;
mod demo;
mod embed;
mod env;
mod eval;
mod grid;
mod import;
mod layers;
mod map;
mod physics;
mod plan;
mod scene;
mod scene_generate;
mod sensor;
