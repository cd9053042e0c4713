//! Sensors: scanning trajectories, rendering against the ground truth, noise, bias command.

mod render;
pub mod trajectory;
