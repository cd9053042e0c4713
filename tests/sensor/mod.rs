//! Sensors: scanning trajectories, capture datasets, rendering against the ground truth, noise,
//! the bias command.

mod capture;
mod golden;
mod render;
pub mod trajectory;
