//! Integration tests, compiled as one binary: one module per area.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;
mod embed;
mod grid;
mod physics;
mod scene;
mod sensor;
