//! Sensors: scanning trajectories (and, with the sensor module, rendering and noise).

pub mod trajectory;
