//! Drawing primitives shared by every picture the crate writes (the SDF-bias plot, the
//! evaluation's top views, the demo's pictures, the map's heat maps); imports nothing else from
//! the crate.
//!
//! Entry points: [`heat_rgb`] (the one blue → green → red colour map), [`put`], [`square`],
//! [`segment`], [`fill_cell`] (pixels on an [`image::RgbImage`]), [`finite_min_max`],
//! [`save_png`].

mod draw;
mod heat;
mod save;

pub use self::draw::{Real, fill_cell, put, segment, square};
pub use self::heat::{finite_min_max, heat_fraction, heat_rgb, heat_rgb_dimmed};
pub use self::save::{VizError, save_png};
