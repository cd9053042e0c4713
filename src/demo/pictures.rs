//! The report's pictures, drawn as PNGs on a top-down raster of the floor: the scene top view
//! with planned paths, and heat maps (SDF slice, similarity to a query) over the exact walls.

use std::path::Path;

use image::{Rgb, RgbImage};

use crate::math::{Vec2, Vec3};
use crate::viz::{
    VizError, fill_cell, finite_min_max, heat_fraction, heat_rgb, save_png, segment, square,
};

/// A top-down grid over the floor rectangle `lo..hi` with square cells; image row 0 is the
/// largest y (north up).
#[derive(Clone, Debug, PartialEq)]
pub struct Raster {
    /// Lower-left corner (x, y), metres.
    pub lo: Vec2,
    /// Cell size, metres.
    pub cell_m: f32,
    /// Cells along x.
    pub width: u32,
    /// Cells along y.
    pub height: u32,
    /// Pixels per cell in the written images.
    pub scale: u32,
}

/// A path drawn on the top view.
#[derive(Clone, Debug, PartialEq)]
pub struct TopViewPath {
    /// Floor waypoints, metres.
    pub waypoints: Vec<Vec2>,
    /// Line colour.
    pub rgb: [u8; 3],
}

/// Distinct colours for paths and legends, in order.
pub const PATH_COLORS: [[u8; 3]; 6] = [
    [220, 40, 40],
    [30, 90, 220],
    [20, 160, 60],
    [200, 120, 0],
    [150, 40, 180],
    [0, 160, 170],
];

impl Raster {
    /// The raster covering `lo..hi` with `cell_m` cells, drawn at a scale that makes the image
    /// about 600 pixels wide (at least 1 pixel per cell).
    pub fn covering(lo: Vec2, hi: Vec2, cell_m: f32) -> Self {
        let width = (((hi.x - lo.x) / cell_m).ceil() as u32).max(1);
        let height = (((hi.y - lo.y) / cell_m).ceil() as u32).max(1);
        let scale = (600 / width.max(height)).clamp(1, 8);
        Self {
            lo,
            cell_m,
            width,
            height,
            scale,
        }
    }

    /// Cell centres at height `z`, row by row from the smallest y.
    pub fn points(&self, z: f32) -> Vec<Vec3> {
        (0..self.height)
            .flat_map(|j| {
                (0..self.width).map(move |i| {
                    Vec3::new(
                        self.lo.x + (i as f32 + 0.5) * self.cell_m,
                        self.lo.y + (j as f32 + 0.5) * self.cell_m,
                        z,
                    )
                })
            })
            .collect()
    }

    fn image(&self) -> RgbImage {
        RgbImage::new(self.width * self.scale, self.height * self.scale)
    }

    fn fill_cell(&self, img: &mut RgbImage, k: usize, rgb: [u8; 3]) {
        let (i, j) = (k as u32 % self.width, k as u32 / self.width);
        if j >= self.height {
            return;
        }
        fill_cell(img, (i, j), self.height, self.scale, rgb);
    }

    /// Pixel position of a floor point.
    fn pixel(&self, p: Vec2) -> (f32, f32) {
        let s = self.scale as f32;
        (
            (p.x - self.lo.x) / self.cell_m * s,
            (self.height as f32 - (p.y - self.lo.y) / self.cell_m) * s,
        )
    }
}

fn dot(img: &mut RgbImage, x: f32, y: f32, r: i64, rgb: [u8; 3]) {
    square(img, x as i64, y as i64, r, rgb);
}

fn line(img: &mut RgbImage, a: (f32, f32), b: (f32, f32), rgb: [u8; 3]) {
    for (x, y) in segment(a, b) {
        dot(img, x, y, 1, rgb);
    }
}

/// Writes the top view: the exact scene at the slice height (`truth_sdf` per raster cell:
/// surfaces black, cells the robot cannot centre on (`< robot_radius_m`) grey, free space
/// white), each path as a coloured line ending in a square, and the start as a black dot.
///
/// # Errors
/// [`VizError`] naming the file when it cannot be written.
pub fn write_top_view(
    path: &Path,
    raster: &Raster,
    truth_sdf: &[f32],
    robot_radius_m: f32,
    paths: &[TopViewPath],
    start: Option<Vec2>,
) -> Result<(), VizError> {
    let mut img = raster.image();
    for (k, &d) in truth_sdf.iter().enumerate() {
        let rgb = if !d.is_finite() || d < 0.03 {
            [30, 30, 30]
        } else if d < robot_radius_m {
            [200, 200, 200]
        } else {
            [255, 255, 255]
        };
        raster.fill_cell(&mut img, k, rgb);
    }
    for p in paths {
        for w in p.waypoints.windows(2) {
            line(&mut img, raster.pixel(w[0]), raster.pixel(w[1]), p.rgb);
        }
        if let Some(g) = p.waypoints.last() {
            let (x, y) = raster.pixel(*g);
            dot(&mut img, x, y, 4, p.rgb);
        }
    }
    if let Some(s) = start {
        let (x, y) = raster.pixel(s);
        dot(&mut img, x, y, 4, [0, 0, 0]);
    }
    save_png(&img, path)
}

/// Writes a heat map of `values` (one per raster cell) between `lo` and `hi` (blue → red;
/// non-finite values black), with the exact surfaces (`truth_sdf < 0.03 m`) drawn in black
/// so the rooms stay recognisable.
///
/// # Errors
/// [`VizError`] naming the file when it cannot be written.
pub fn write_heat_map(
    path: &Path,
    raster: &Raster,
    values: &[f32],
    lo: f32,
    hi: f32,
    truth_sdf: &[f32],
) -> Result<(), VizError> {
    let mut img = raster.image();
    for (k, &v) in values.iter().enumerate() {
        let wall = truth_sdf.get(k).is_some_and(|d| *d < 0.03);
        let rgb = if wall || !v.is_finite() {
            [0, 0, 0]
        } else {
            heat_rgb(heat_fraction(v, lo, hi))
        };
        raster.fill_cell(&mut img, k, rgb);
    }
    save_png(&img, path)
}

/// Writes the images at `inputs` side by side (top-aligned, 8 white pixels apart) as one PNG.
///
/// # Errors
/// [`VizError`] naming the file that cannot be read or written.
pub fn write_side_by_side(path: &Path, inputs: &[&Path]) -> Result<(), VizError> {
    let images = inputs
        .iter()
        .map(|p| {
            image::open(p)
                .map(|i| i.to_rgb8())
                .map_err(|source| VizError {
                    path: p.to_path_buf(),
                    source,
                })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let gap = 8;
    let width =
        images.iter().map(|i| i.width()).sum::<u32>() + gap * images.len().saturating_sub(1) as u32;
    let height = images.iter().map(|i| i.height()).max().unwrap_or(1);
    let mut out = RgbImage::from_pixel(width.max(1), height.max(1), Rgb([255, 255, 255]));
    let mut x = 0;
    for img in &images {
        image::imageops::replace(&mut out, img, i64::from(x), 0);
        x += img.width() + gap;
    }
    save_png(&out, path)
}

/// The finite minimum and maximum of `values` (`(0, 1)` when none is finite or all equal).
pub fn finite_range(values: &[f32]) -> (f32, f32) {
    let (lo, hi) = finite_min_max(values);
    if lo.is_finite() && hi > lo {
        (lo, hi)
    } else {
        (0.0, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn raster_cells_and_pixels_line_up() {
        let r = Raster::covering(Vec2::new(-1.0, 0.0), Vec2::new(1.0, 1.0), 0.5);
        assert_eq!((r.width, r.height), (4, 2));
        let pts = r.points(0.5);
        assert_eq!(pts.len(), 8);
        assert_eq!(pts[0], Vec3::new(-0.75, 0.25, 0.5));
        assert_eq!(pts[5], Vec3::new(-0.25, 0.75, 0.5));
        // North up: the top-left pixel is the cell at the smallest x and the largest y.
        let (x, y) = r.pixel(Vec2::new(-1.0, 1.0));
        assert_eq!((x, y), (0.0, 0.0));
        let (x, y) = r.pixel(Vec2::new(1.0, 0.0));
        assert_eq!((x, y), ((4 * r.scale) as f32, (2 * r.scale) as f32));
    }

    #[test]
    fn pictures_colour_the_right_cells() {
        let dir = tempfile::tempdir().unwrap();
        let r = Raster {
            lo: Vec2::ZERO,
            cell_m: 1.0,
            width: 2,
            height: 2,
            scale: 1,
        };
        // Cells in raster order: (0,0) (1,0) (0,1) (1,1); (0,1) is a wall.
        let truth = [1.0, 1.0, 0.0, 0.2];
        let p = dir.path().join("top.png");
        write_top_view(&p, &r, &truth, 0.3, &[], None).unwrap();
        let img = image::open(&p).unwrap().to_rgb8();
        // Image row 0 is y = 1: the wall (0,1) top left, the grey cell (1,1) top right.
        assert_eq!(img.get_pixel(0, 0).0, [30, 30, 30]);
        assert_eq!(img.get_pixel(1, 0).0, [200, 200, 200]);
        assert_eq!(img.get_pixel(0, 1).0, [255, 255, 255]);
        let h = dir.path().join("heat.png");
        write_heat_map(&h, &r, &[0.0, 1.0, 0.5, f32::NAN], 0.0, 1.0, &truth).unwrap();
        let img = image::open(&h).unwrap().to_rgb8();
        assert_eq!(img.get_pixel(0, 1).0, [0, 0, 255]);
        assert_eq!(img.get_pixel(1, 1).0, [255, 0, 0]);
        assert_eq!(img.get_pixel(0, 0).0, [0, 0, 0]);
        assert_eq!(img.get_pixel(1, 0).0, [0, 0, 0]);
        assert_eq!(finite_range(&[f32::NAN, 2.0, -1.0]), (-1.0, 2.0));
        assert_eq!(finite_range(&[f32::NAN]), (0.0, 1.0));
    }
}
