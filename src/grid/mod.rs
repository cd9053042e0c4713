//! 2-D grids over the floor: occupancy, A*, distance fields, line of sight, regions.
//!
//! Shared by capture trajectories, the occupancy baseline, the planners and the environment's
//! geodesic distances. Entry points: [`Grid2`], [`astar`], [`distance_field`],
//! [`line_of_sight`], [`segment_is_free`], [`smooth_path`], [`reachable_from`].

mod astar;
mod components;
mod grid2;
mod line_of_sight;

pub use self::astar::{astar, astar_weighted, distance_field, octile, path_length_m};
pub use self::components::{largest_free_region, reachable_from};
pub use self::grid2::{Cell, Grid2, OccupancyGrid};
pub use self::line_of_sight::{
    bresenham, line_of_sight, segment_is_free, shortcut_points, smooth_path, taut_points,
};
