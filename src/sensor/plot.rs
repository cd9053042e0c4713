//! [`LinePlot`]: a minimal line-and-marker plot written as PNG (axes, decade grid, numeric tick
//! labels in a built-in 3 x 5 pixel font), enough for the SDF-bias curve.

use std::path::Path;

use image::{Rgb, RgbImage};

use super::error::SensorError;
use crate::viz::{put, save_png, segment, square};

/// One data series.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// `(x, y)` points, in data units.
    pub points: Vec<(f64, f64)>,
    /// Colour.
    pub rgb: [u8; 3],
    /// Draw connecting lines (`true`) or square markers (`false`).
    pub line: bool,
}

/// A plot with a log-10 x axis and a linear y axis.
#[derive(Clone, Debug, PartialEq)]
pub struct LinePlot {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// The series, drawn in order.
    pub series: Vec<Series>,
}

/// 3 x 5 glyphs for `0-9 . - e`, one row per `u8` (3 low bits, MSB left).
fn glyph(c: char) -> Option<[u8; 5]> {
    Some(match c {
        '0' => [7, 5, 5, 5, 7],
        '1' => [2, 6, 2, 2, 7],
        '2' => [7, 1, 7, 4, 7],
        '3' => [7, 1, 7, 1, 7],
        '4' => [5, 5, 7, 1, 1],
        '5' => [7, 4, 7, 1, 7],
        '6' => [7, 4, 7, 5, 7],
        '7' => [7, 1, 1, 1, 1],
        '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 7],
        '.' => [0, 0, 0, 0, 2],
        '-' => [0, 0, 7, 0, 0],
        'e' => [0, 7, 7, 4, 7],
        _ => return None,
    })
}

fn text(img: &mut RgbImage, x: i64, y: i64, s: &str, scale: i64) {
    let mut cx = x;
    for ch in s.chars() {
        if let Some(g) = glyph(ch) {
            for (row, bits) in g.iter().enumerate() {
                for col in 0..3 {
                    if bits & (4 >> col) != 0 {
                        for dy in 0..scale {
                            for dx in 0..scale {
                                put(
                                    img,
                                    cx + col * scale + dx,
                                    y + row as i64 * scale + dy,
                                    [0, 0, 0],
                                );
                            }
                        }
                    }
                }
            }
        }
        cx += 4 * scale;
    }
}

/// A 2-pixel-thick line (each point rounded, and the pixel below it).
fn line(img: &mut RgbImage, a: (f64, f64), b: (f64, f64), c: [u8; 3]) {
    for (x, y) in segment(a, b) {
        let (x, y) = (x.round() as i64, y.round() as i64);
        put(img, x, y, c);
        put(img, x, y + 1, c);
    }
}

impl LinePlot {
    /// Renders the plot; the axes span the data (x in decades, y padded by 5 %).
    pub fn render(&self) -> RgbImage {
        let mut img = RgbImage::from_pixel(self.width, self.height, Rgb([255, 255, 255]));
        let pts = self
            .series
            .iter()
            .flat_map(|s| &s.points)
            .filter(|p| p.0 > 0.0);
        let (mut x_lo, mut x_hi, mut y_lo, mut y_hi) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for &(x, y) in pts {
            x_lo = x_lo.min(x.log10());
            x_hi = x_hi.max(x.log10());
            y_lo = y_lo.min(y);
            y_hi = y_hi.max(y);
        }
        if !x_lo.is_finite() || !y_lo.is_finite() {
            return img;
        }
        let (x_lo, x_hi) = (x_lo.floor(), x_hi.ceil().max(x_lo.floor() + 1.0));
        let pad = ((y_hi - y_lo) * 0.05).max(1e-9);
        let (y_lo, y_hi) = (y_lo - pad, y_hi + pad);
        let (left, right, top, bottom) = (
            70.0,
            self.width as f64 - 50.0,
            20.0,
            self.height as f64 - 40.0,
        );
        let sx = |x: f64| left + (x.log10() - x_lo) / (x_hi - x_lo) * (right - left);
        let sy = |y: f64| bottom - (y - y_lo) / (y_hi - y_lo) * (bottom - top);
        // Grid and ticks.
        let grey = [220, 220, 220];
        let mut d = x_lo;
        while d <= x_hi + 1e-9 {
            let x = sx(10f64.powf(d));
            line(&mut img, (x, top), (x, bottom), grey);
            text(
                &mut img,
                x as i64 - 8,
                bottom as i64 + 8,
                &format!("{}", 10f64.powf(d)),
                2,
            );
            d += 1.0;
        }
        for k in 0..=4 {
            let y = y_lo + (y_hi - y_lo) * k as f64 / 4.0;
            line(&mut img, (left, sy(y)), (right, sy(y)), grey);
            text(&mut img, 4, sy(y) as i64 - 5, &format!("{y:.4}"), 2);
        }
        line(&mut img, (left, bottom), (right, bottom), [0, 0, 0]);
        line(&mut img, (left, top), (left, bottom), [0, 0, 0]);
        for s in &self.series {
            let p: Vec<(f64, f64)> = s
                .points
                .iter()
                .filter(|p| p.0 > 0.0)
                .map(|&(x, y)| (sx(x), sy(y)))
                .collect();
            if s.line {
                for w in p.windows(2) {
                    line(&mut img, w[0], w[1], s.rgb);
                }
            } else {
                for &(x, y) in &p {
                    square(&mut img, x as i64, y as i64, 3, s.rgb);
                }
            }
        }
        img
    }

    /// Renders and writes the plot as PNG.
    pub fn save_png(&self, path: &Path) -> Result<(), SensorError> {
        save_png(&self.render(), path).map_err(|e| SensorError::Image {
            path: e.path,
            source: e.source,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_series_where_expected() {
        let plot = LinePlot {
            width: 400,
            height: 300,
            series: vec![Series {
                points: vec![(1.0, 0.0), (100.0, 1.0)],
                rgb: [255, 0, 0],
                line: true,
            }],
        };
        let img = plot.render();
        let red = img.pixels().filter(|p| p.0 == [255, 0, 0]).count();
        assert!(red > 300, "{red}");
        // The curve rises to the right: red pixels near the bottom-left and top-right corners.
        let near = |x0: u32, y0: u32| {
            (x0.saturating_sub(6)..x0 + 6).any(|x| {
                (y0.saturating_sub(6)..y0 + 6).any(|y| img.get_pixel(x, y).0 == [255, 0, 0])
            })
        };
        assert!(near(70, 247));
        assert!(near(350, 32));
    }
}
