//! Sensors: scanning trajectories, capture datasets, rendering against the ground truth, noise,
//! the bias command.

mod capture;
mod depth_reference;
mod golden;
mod render;
pub mod trajectory;
