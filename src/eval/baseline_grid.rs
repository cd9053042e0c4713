//! The baseline's map: the point-cloud occupancy grid of captured frames.

use crate::grid::OccupancyGrid;
use crate::map::TrainingData;
use crate::math::Vec2;
use crate::sensor::{OccupancyConfig, OccupancyMapBuilder};

/// The inflated occupancy grid ([`OccupancyMapBuilder::build`]) of every frame of `data` over
/// the floor rectangle `lo..hi` (metres) for a floor at `floor_z`.
pub fn baseline_grid(
    data: &dyn TrainingData,
    lo: Vec2,
    hi: Vec2,
    floor_z: f32,
    config: OccupancyConfig,
) -> OccupancyGrid {
    let mut builder = OccupancyMapBuilder::new(lo, hi, floor_z, config);
    for i in 0..data.frame_count() {
        builder.add_frame(&data.frame(i).points);
    }
    builder.build()
}
