//! Named colours and materials for generated furniture (the names go into descriptions).

use rand::Rng;
use rand::seq::IndexedRandom;

use crate::scene::Material;

/// A colour with the name used in descriptions ("navy blue").
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Color {
    /// The colour's name as written in descriptions.
    pub name: &'static str,
    /// RGB in `[0, 1]` (the renderer's shading space).
    pub rgb: [f32; 3],
}

impl Color {
    /// The opaque material of this colour.
    pub fn material(&self) -> Material {
        Material::from_rgb(self.rgb[0], self.rgb[1], self.rgb[2])
    }
}

const fn c(name: &'static str, r: f32, g: f32, b: f32) -> Color {
    Color {
        name,
        rgb: [r, g, b],
    }
}

/// Upholstery colours (sofas, armchairs, blankets, seats).
pub const FABRIC: &[Color] = &[
    c("grey", 0.55, 0.55, 0.56),
    c("beige", 0.82, 0.74, 0.60),
    c("navy blue", 0.13, 0.18, 0.38),
    c("dark green", 0.16, 0.35, 0.22),
    c("burgundy", 0.50, 0.10, 0.16),
    c("mustard yellow", 0.83, 0.64, 0.17),
    c("teal", 0.10, 0.48, 0.50),
    c("charcoal", 0.22, 0.23, 0.25),
    c("cream", 0.93, 0.90, 0.80),
    c("light blue", 0.55, 0.70, 0.85),
];

/// Wood finishes (tables, shelves, frames).
pub const WOOD: &[Color] = &[
    c("oak", 0.66, 0.49, 0.30),
    c("walnut", 0.37, 0.24, 0.15),
    c("pine", 0.82, 0.67, 0.45),
    c("cherry wood", 0.55, 0.25, 0.16),
    c("white-painted wood", 0.92, 0.92, 0.90),
    c("black-painted wood", 0.12, 0.12, 0.12),
];

/// Appliance finishes (refrigerators, stoves, washing machines).
pub const APPLIANCE: &[Color] = &[
    c("white", 0.94, 0.94, 0.93),
    c("stainless steel", 0.72, 0.73, 0.75),
    c("black", 0.08, 0.08, 0.09),
];

/// Bright accent colours (pots, bicycles, books, jackets).
pub const BRIGHT: &[Color] = &[
    c("red", 0.80, 0.12, 0.12),
    c("blue", 0.15, 0.30, 0.80),
    c("green", 0.20, 0.62, 0.25),
    c("yellow", 0.93, 0.80, 0.15),
    c("orange", 0.93, 0.50, 0.12),
    c("purple", 0.45, 0.22, 0.62),
    c("pink", 0.92, 0.52, 0.65),
    c("turquoise", 0.20, 0.75, 0.72),
];

/// Countertop finishes.
pub const STONE: &[Color] = &[
    c("grey granite", 0.45, 0.45, 0.47),
    c("black granite", 0.10, 0.10, 0.11),
    c("white marble", 0.93, 0.93, 0.92),
    c("butcher-block wood", 0.62, 0.45, 0.28),
];

/// Plant pot colours.
pub const POT: &[Color] = &[
    c("terracotta", 0.72, 0.38, 0.24),
    c("white", 0.95, 0.95, 0.94),
    c("black", 0.10, 0.10, 0.11),
    c("red", 0.80, 0.12, 0.12),
    c("blue", 0.15, 0.30, 0.80),
    c("yellow", 0.93, 0.80, 0.15),
];

/// Floor finishes of rooms.
pub const FLOOR: &[Color] = &[
    c("light oak parquet", 0.74, 0.58, 0.40),
    c("dark wood", 0.40, 0.27, 0.17),
    c("grey tile", 0.62, 0.63, 0.64),
    c("beige tile", 0.80, 0.75, 0.65),
    c("grey carpet", 0.45, 0.46, 0.48),
];

/// Wall paints.
pub const WALL: &[Color] = &[
    c("white", 0.93, 0.93, 0.91),
    c("off-white", 0.90, 0.88, 0.82),
    c("pale yellow", 0.93, 0.89, 0.70),
    c("light grey", 0.80, 0.81, 0.82),
    c("sage green", 0.70, 0.77, 0.66),
    c("pale blue", 0.75, 0.83, 0.90),
];

/// Fixed colours used for details.
pub mod fixed {
    use super::{Color, c};
    /// Dark glass of screens and oven windows.
    pub const SCREEN: Color = c("black", 0.03, 0.03, 0.04);
    /// Metal handles, legs, rails.
    pub const METAL: Color = c("steel", 0.65, 0.66, 0.68);
    /// Dark metal or plastic (bicycle tyres, casters, burners).
    pub const DARK: Color = c("black", 0.10, 0.10, 0.11);
    /// Ceramic of sanitary ware.
    pub const CERAMIC: Color = c("white", 0.96, 0.96, 0.95);
    /// Mattress and pillow cloth.
    pub const LINEN: Color = c("white", 0.95, 0.95, 0.93);
    /// Potting soil.
    pub const SOIL: Color = c("brown", 0.25, 0.17, 0.10);
    /// Leaves.
    pub const LEAF: Color = c("green", 0.18, 0.48, 0.16);
    /// Mirror glass.
    pub const MIRROR: Color = c("silver", 0.80, 0.85, 0.88);
    /// Whiteboard surface.
    pub const BOARD: Color = c("white", 0.98, 0.98, 0.98);
    /// Plain white paint (ceilings).
    pub const CEILING: Color = c("white", 0.96, 0.96, 0.96);
}

/// A uniformly chosen colour of `palette` (which must not be empty; the palettes above are not).
pub fn pick<R: Rng>(rng: &mut R, palette: &[Color]) -> Color {
    palette.choose(rng).copied().unwrap_or(fixed::METAL)
}
