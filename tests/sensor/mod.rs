//! Sensors: scanning trajectories (and, with the sensor module, rendering and noise).

mod capture;
pub mod trajectory;
