//! [`Frame`]: one rendered RGB-D + semantic image.

use crate::math::Vec3;

/// One rendered image, all channels row-major (rows top to bottom), `width * height` pixels.
///
/// A pixel is valid when its depth is > 0; invalid pixels (no hit, or dropped by a noise model)
/// have depth 0, instance id 0, the background colour and a zero normal.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Frame {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Depth along the optical axis, metres; 0 = invalid.
    pub depth_m: Vec<f32>,
    /// Shaded colour, sRGB-ish bytes.
    pub rgb: Vec<[u8; 3]>,
    /// Instance id of the object seen (`SceneObject::instance_id`), 0 = none.
    pub instance_id: Vec<u32>,
    /// World-frame unit surface normals facing the camera, when requested.
    pub normals: Option<Vec<Vec3>>,
}

impl Frame {
    /// Number of pixels.
    pub fn pixel_count(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// The row-major pixel index of `(u, v)`.
    pub fn index(&self, u: u32, v: u32) -> usize {
        v as usize * self.width as usize + u as usize
    }

    /// Whether pixel `i` holds a measurement (depth > 0).
    pub fn is_valid(&self, i: usize) -> bool {
        self.depth_m[i] > 0.0
    }

    /// The validity mask (`depth > 0`), row-major.
    pub fn valid_mask(&self) -> Vec<bool> {
        self.depth_m.iter().map(|&d| d > 0.0).collect()
    }

    /// Marks pixel `i` invalid (depth 0, id 0, colour and normal kept as background values).
    pub fn invalidate(&mut self, i: usize, background: [u8; 3]) {
        self.depth_m[i] = 0.0;
        self.instance_id[i] = 0;
        self.rgb[i] = background;
        if let Some(n) = &mut self.normals {
            n[i] = Vec3::ZERO;
        }
    }
}
