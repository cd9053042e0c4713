//! Top-down pictures of a report: the true free space, planners' paths, similarity heat maps.

use std::path::{Path, PathBuf};

use image::RgbImage;

use crate::grid::Grid2;
use crate::math::Vec2;
use crate::viz::{
    fill_cell, finite_min_max, heat_fraction, heat_rgb_dimmed, save_png, segment, square,
};

use super::error::EvalError;

/// Pixels per grid cell.
const SCALE: u32 = 3;

/// Planner colours, by planner index.
const COLOURS: [([u8; 3], &str); 8] = [
    ([120, 120, 120], "grey"),
    ([230, 160, 0], "orange"),
    ([0, 150, 230], "sky blue"),
    ([0, 160, 110], "green"),
    ([200, 0, 200], "magenta"),
    ([220, 0, 0], "red"),
    ([0, 0, 0], "black"),
    ([120, 60, 0], "brown"),
];

/// Name of the colour of planner `i`.
pub(crate) fn colour_name(i: usize) -> &'static str {
    COLOURS[i % COLOURS.len()].1
}

/// One query's picture.
#[derive(Clone, Debug)]
pub(crate) struct QueryPlot {
    pub query: String,
    /// The map's similarity over the floor (NaN where not evaluated).
    pub heat: Grid2<f32>,
    /// Per episode, per planner: the path.
    pub paths: Vec<Vec<Vec<Vec2>>>,
}

/// What the pictures are drawn from.
#[derive(Clone, Debug)]
pub(crate) struct PlotData {
    /// True free space (`true` = the robot fits).
    pub free: Grid2<bool>,
    /// Per pair, per planner: the path.
    pub pair_paths: Vec<Vec<Vec<Vec2>>>,
    pub query_plots: Vec<QueryPlot>,
    /// Free space of the first grid planner on the map (`true` = free), on `free`'s cells;
    /// `None` without a grid planner.
    pub map_free: Option<Grid2<bool>>,
}

impl PlotData {
    /// The map's free space against the truth's: the fractions of the true free cells the map
    /// blocks, and of the true blocked cells it calls free; `None` without a map grid.
    pub fn free_space_agreement(&self) -> Option<(f64, f64)> {
        let map = self.map_free.as_ref()?;
        let (mut free, mut closed, mut blocked, mut opened) = (0usize, 0usize, 0usize, 0usize);
        for (t, m) in self.free.data.iter().zip(&map.data) {
            match (t, m) {
                (true, m) => {
                    free += 1;
                    closed += usize::from(!m);
                }
                (false, m) => {
                    blocked += 1;
                    opened += usize::from(*m);
                }
            }
        }
        let ratio = |a: usize, b: usize| if b == 0 { 0.0 } else { a as f64 / b as f64 };
        Some((ratio(closed, free), ratio(opened, blocked)))
    }
}

struct Canvas<'a> {
    img: RgbImage,
    grid: &'a Grid2<bool>,
}

impl Canvas<'_> {
    fn pixel_of(&self, p: Vec2) -> (f32, f32) {
        let g = self.grid;
        let s = SCALE as f32;
        let x = (p.x - g.origin.x) / g.cell_m * s;
        let y = (g.height as f32 * s) - (p.y - g.origin.y) / g.cell_m * s;
        (x, y)
    }

    fn dot(&mut self, x: f32, y: f32, r: i64, c: [u8; 3]) {
        square(&mut self.img, x as i64, y as i64, r, c);
    }

    fn path(&mut self, points: &[Vec2], c: [u8; 3]) {
        for w in points.windows(2) {
            for (x, y) in segment(self.pixel_of(w[0]), self.pixel_of(w[1])) {
                self.dot(x, y, 0, c);
            }
        }
        if let (Some(s), Some(e)) = (points.first(), points.last()) {
            let (sx, sy) = self.pixel_of(*s);
            self.dot(sx, sy, 2, [0, 200, 0]);
            let (ex, ey) = self.pixel_of(*e);
            self.dot(ex, ey, 2, c);
        }
    }
}

/// Fills cell `(cx, cy)` of `grid` as a `SCALE x SCALE` block, north up.
fn fill_grid_cell(img: &mut RgbImage, grid: &Grid2<bool>, (cx, cy): (usize, usize), c: [u8; 3]) {
    fill_cell(img, (cx as u32, cy as u32), grid.height as u32, SCALE, c);
}

/// A canvas of the free space: white free, dark grey blocked; with `heat`, free cells coloured
/// blue (low) to red (high) over the heat map's range.
fn background<'a>(free: &'a Grid2<bool>, heat: Option<&Grid2<f32>>) -> Canvas<'a> {
    let mut img = RgbImage::new(free.width as u32 * SCALE, free.height as u32 * SCALE);
    let range = heat.map(|h| finite_min_max(&h.data));
    for i in 0..free.data.len() {
        let (cx, cy) = free.cell_of_index(i);
        let mut c = if free.data[i] {
            [255, 255, 255]
        } else {
            [70, 70, 70]
        };
        if let (Some(h), Some((lo, hi))) = (heat, range)
            && let Some(&v) = h.data.get(i).filter(|v| v.is_finite())
        {
            let dim = if free.data[i] { 1.0 } else { 0.45 };
            c = heat_rgb_dimmed(heat_fraction(v, lo, hi), dim);
        }
        fill_grid_cell(&mut img, free, (cx, cy), c);
    }
    Canvas { img, grid: free }
}

/// Colours of the map-against-truth picture: free in both, blocked in both, free in truth
/// but blocked on the map (closed by the map), blocked in truth but free on the map (opened).
const AGREEMENT_COLOURS: [[u8; 3]; 4] =
    [[255, 255, 255], [70, 70, 70], [230, 40, 40], [40, 90, 230]];

/// The map's free space against the true one (see [`AGREEMENT_COLOURS`]).
fn agreement_canvas<'a>(truth: &'a Grid2<bool>, map: &Grid2<bool>) -> Canvas<'a> {
    let mut img = RgbImage::new(truth.width as u32 * SCALE, truth.height as u32 * SCALE);
    for i in 0..truth.data.len() {
        let (cx, cy) = truth.cell_of_index(i);
        let on_map = map.data.get(i).copied().unwrap_or(false);
        let c = match (truth.data[i], on_map) {
            (true, true) => AGREEMENT_COLOURS[0],
            (false, false) => AGREEMENT_COLOURS[1],
            (true, false) => AGREEMENT_COLOURS[2],
            (false, true) => AGREEMENT_COLOURS[3],
        };
        fill_grid_cell(&mut img, truth, (cx, cy), c);
    }
    Canvas { img, grid: truth }
}

/// Writes `pairs.png`, `query_<i>.png` and (with a map grid) `free_space.png` into `dir`;
/// returns the files.
pub(crate) fn write_pictures(plot: &PlotData, dir: &Path) -> Result<Vec<PathBuf>, EvalError> {
    if plot.free.data.is_empty() {
        return Ok(Vec::new());
    }
    let mut files = Vec::new();
    let mut canvas = background(&plot.free, None);
    for pair in &plot.pair_paths {
        for (i, path) in pair.iter().enumerate() {
            canvas.path(path, COLOURS[i % COLOURS.len()].0);
        }
    }
    let file = dir.join("pairs.png");
    save_png(&canvas.img, &file)?;
    files.push(file);
    for (k, q) in plot.query_plots.iter().enumerate() {
        let mut canvas = background(&plot.free, Some(&q.heat));
        for episode in &q.paths {
            for (i, path) in episode.iter().enumerate() {
                canvas.path(path, COLOURS[i % COLOURS.len()].0);
            }
        }
        let file = dir.join(format!("query_{k}.png"));
        save_png(&canvas.img, &file)?;
        files.push(file);
    }
    if let Some(map) = &plot.map_free {
        let mut canvas = agreement_canvas(&plot.free, map);
        for pair in &plot.pair_paths {
            if let Some(path) = pair.get(1) {
                canvas.path(path, COLOURS[1].0);
            }
        }
        let file = dir.join("free_space.png");
        save_png(&canvas.img, &file)?;
        files.push(file);
    }
    Ok(files)
}

/// Writes a top view of `free` (`true` = free: white; blocked dark grey) with `paths` drawn
/// in the planner colours (path `i` in colour `i`) to `file` (PNG).
///
/// # Errors
/// [`EvalError::Write`] naming the file.
pub fn write_paths_png(
    file: &Path,
    free: &Grid2<bool>,
    paths: &[Vec<Vec2>],
) -> Result<(), EvalError> {
    let mut canvas = background(free, None);
    for (i, path) in paths.iter().enumerate() {
        canvas.path(path, COLOURS[i % COLOURS.len()].0);
    }
    Ok(save_png(&canvas.img, file)?)
}
