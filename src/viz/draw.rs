//! Pixels on an [`RgbImage`]: single pixels and squares clipped to the image, the points of a
//! line segment, and a grid cell as a block of pixels (north up).

use std::ops::{Add, Div, Mul, Sub};

use image::{Rgb, RgbImage};

/// The float type pixel positions are computed in: `f32` or `f64` (each caller keeps the
/// precision its pictures were drawn with).
pub trait Real:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self>
{
    /// `n` as this type.
    fn from_usize(n: usize) -> Self;
    /// `|self|`.
    fn abs(self) -> Self;
    /// The larger of two values (the other one when either is NaN).
    fn max(self, other: Self) -> Self;
    /// `ceil(self)` as a count (0 for negative or NaN values).
    fn ceil_usize(self) -> usize;
}

macro_rules! real {
    ($t:ty) => {
        impl Real for $t {
            fn from_usize(n: usize) -> Self {
                n as $t
            }
            fn abs(self) -> Self {
                <$t>::abs(self)
            }
            fn max(self, other: Self) -> Self {
                <$t>::max(self, other)
            }
            fn ceil_usize(self) -> usize {
                self.ceil() as usize
            }
        }
    };
}
real!(f32);
real!(f64);

/// Sets the pixel `(x, y)` (column, row) when it lies inside the image.
pub fn put(img: &mut RgbImage, x: i64, y: i64, rgb: [u8; 3]) {
    if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
        img.put_pixel(x as u32, y as u32, Rgb(rgb));
    }
}

/// Fills the `(2 r + 1)²` square centred on the pixel `(x, y)`, clipped to the image
/// (`r = 0`: one pixel).
pub fn square(img: &mut RgbImage, x: i64, y: i64, r: i64, rgb: [u8; 3]) {
    for dy in -r..=r {
        for dx in -r..=r {
            put(img, x + dx, y + dy, rgb);
        }
    }
}

/// Points along the segment `a → b` in pixel coordinates, one per pixel of its longer side
/// (both ends included; a point segment gives its point twice).
pub fn segment<T: Real>(a: (T, T), b: (T, T)) -> impl Iterator<Item = (T, T)> {
    let n = (b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil_usize().max(1);
    (0..=n).map(move |k| {
        let t = T::from_usize(k) / T::from_usize(n);
        (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1))
    })
}

/// Fills grid cell `(cx, cy)` (`cy` counted from the bottom of a grid `height_cells` tall, so
/// that image row 0 shows the largest y: north up) as a `scale x scale` block.
///
/// # Panics
/// When the block lies outside the image.
pub fn fill_cell(
    img: &mut RgbImage,
    (cx, cy): (u32, u32),
    height_cells: u32,
    scale: u32,
    rgb: [u8; 3],
) {
    let y0 = (height_cells - 1 - cy) * scale;
    for dy in 0..scale {
        for dx in 0..scale {
            img.put_pixel(cx * scale + dx, y0 + dy, Rgb(rgb));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn squares_clip_and_segments_cover_every_pixel() {
        let mut img = RgbImage::new(4, 3);
        square(&mut img, 0, 0, 1, [9, 9, 9]);
        let set: usize = img.pixels().filter(|p| p.0 == [9, 9, 9]).count();
        assert_eq!(set, 4);
        put(&mut img, -1, 7, [1, 1, 1]);
        let pts: Vec<(f32, f32)> = segment((0.0f32, 0.0), (3.0, 1.0)).collect();
        assert_eq!(pts.len(), 4);
        assert_eq!(pts[0], (0.0, 0.0));
        assert_eq!(pts[3], (3.0, 1.0));
        let pts: Vec<(f64, f64)> = segment((2.0f64, 2.0), (2.0, 2.0)).collect();
        assert_eq!(pts, [(2.0, 2.0), (2.0, 2.0)]);
    }

    #[test]
    fn cells_are_drawn_north_up() {
        let mut img = RgbImage::new(4, 6);
        fill_cell(&mut img, (1, 0), 3, 2, [5, 5, 5]);
        for (x, y) in [(2, 4), (3, 4), (2, 5), (3, 5)] {
            assert_eq!(img.get_pixel(x, y).0, [5, 5, 5]);
        }
        assert_eq!(img.pixels().filter(|p| p.0 == [5, 5, 5]).count(), 4);
    }
}
