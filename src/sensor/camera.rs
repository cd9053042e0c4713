//! Pinhole intrinsics and the posed [`Camera`].
//!
//! # Camera frame convention
//! The camera frame is **x forward (the optical axis), y left, z up**, matching the Z-up world:
//! a camera with the identity pose `world_from_camera` looks along world +X with its image
//! "up" along world +Z. Pixel `(u, v)` (column `u` left to right, row `v` top to bottom, pixel
//! centres at `u + 0.5`, `v + 0.5`) sees along the camera-frame direction
//! `(1, -(u + 0.5 - cx) / fx, -(v + 0.5 - cy) / fy)`. Depth is the distance along the optical axis
//! (x), i.e. the ray parameter for that un-normalised direction.

use serde::{Deserialize, Serialize};

use crate::math::{Affine3A, Mat3, Vec2, Vec3};

use super::error::SensorError;

/// Horizontal field of view of the Intel RealSense D435 depth camera (degrees).
pub const D435_HFOV_DEG: f32 = 87.0;
/// Vertical field of view of the Intel RealSense D435 depth camera (degrees).
pub const D435_VFOV_DEG: f32 = 58.0;
/// Height of the Stretch robot's head camera above the floor (metres).
pub const STRETCH_HEAD_HEIGHT_M: f32 = 1.31;

/// Pinhole intrinsics in pixels.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    /// Focal length along image columns (pixels).
    pub fx: f32,
    /// Focal length along image rows (pixels).
    pub fy: f32,
    /// Principal point column (pixels; `width / 2` for a centred axis).
    pub cx: f32,
    /// Principal point row (pixels).
    pub cy: f32,
    /// Image width (pixels).
    pub width: u32,
    /// Image height (pixels).
    pub height: u32,
}

impl Default for Intrinsics {
    /// The D435 field of view at 160 x 120 (the training resolution).
    fn default() -> Self {
        Self::d435(160, 120)
    }
}

impl Intrinsics {
    /// Intrinsics from explicit values, validated: focal lengths finite and > 0, principal
    /// point finite, size >= 1.
    pub fn new(
        fx: f32,
        fy: f32,
        cx: f32,
        cy: f32,
        width: u32,
        height: u32,
    ) -> Result<Self, SensorError> {
        let i = Self {
            fx,
            fy,
            cx,
            cy,
            width,
            height,
        };
        i.validate()?;
        Ok(i)
    }

    /// Checks the values (see [`Intrinsics::new`]).
    pub fn validate(&self) -> Result<(), SensorError> {
        for (field, v) in [("intrinsics.fx", self.fx), ("intrinsics.fy", self.fy)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(SensorError::invalid(
                    field,
                    v,
                    "a finite focal length > 0 pixels",
                ));
            }
        }
        for (field, v) in [("intrinsics.cx", self.cx), ("intrinsics.cy", self.cy)] {
            if !v.is_finite() {
                return Err(SensorError::invalid(field, v, "a finite principal point"));
            }
        }
        for (field, v) in [
            ("intrinsics.width", self.width),
            ("intrinsics.height", self.height),
        ] {
            if v == 0 {
                return Err(SensorError::invalid(field, v, "an image size >= 1 pixel"));
            }
        }
        Ok(())
    }

    /// Centred intrinsics with the given full horizontal and vertical fields of view (radians,
    /// each in `(0, pi)`).
    pub fn from_fov(
        width: u32,
        height: u32,
        hfov_rad: f32,
        vfov_rad: f32,
    ) -> Result<Self, SensorError> {
        for (field, v) in [("hfov_rad", hfov_rad), ("vfov_rad", vfov_rad)] {
            if !(v > 0.0 && v < std::f32::consts::PI) {
                return Err(SensorError::invalid(
                    field,
                    v,
                    "a field of view in (0, pi) radians",
                ));
            }
        }
        let w = width as f32;
        let h = height as f32;
        Self::new(
            0.5 * w / (0.5 * hfov_rad).tan(),
            0.5 * h / (0.5 * vfov_rad).tan(),
            0.5 * w,
            0.5 * h,
            width,
            height,
        )
    }

    /// The RealSense D435 depth field of view (87 x 58 degrees) at any resolution (pixels are
    /// square only at the native 16:9 aspect).
    pub fn d435(width: u32, height: u32) -> Self {
        let w = width.max(1) as f32;
        let h = height.max(1) as f32;
        Self {
            fx: 0.5 * w / (0.5 * D435_HFOV_DEG.to_radians()).tan(),
            fy: 0.5 * h / (0.5 * D435_VFOV_DEG.to_radians()).tan(),
            cx: 0.5 * w,
            cy: 0.5 * h,
            width: width.max(1),
            height: height.max(1),
        }
    }

    /// Number of pixels.
    pub fn pixel_count(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// The camera-frame ray direction through the centre of pixel `(u, v)`, with unit
    /// forward (x) component, so its ray parameter is the depth along the optical axis.
    #[inline]
    pub fn pixel_direction(&self, u: u32, v: u32) -> Vec3 {
        Vec3::new(
            1.0,
            -((u as f32 + 0.5 - self.cx) / self.fx),
            -((v as f32 + 0.5 - self.cy) / self.fy),
        )
    }

    /// Projects a camera-frame point to continuous pixel coordinates `(u, v)` (pixel `(i, j)`
    /// covers `[i, i+1) x [j, j+1)`); `None` behind the camera (`x <= 0`).
    pub fn project(&self, point_in_camera: Vec3) -> Option<Vec2> {
        if point_in_camera.x <= 0.0 {
            return None;
        }
        let inv = 1.0 / point_in_camera.x;
        Some(Vec2::new(
            self.cx - self.fx * point_in_camera.y * inv,
            self.cy - self.fy * point_in_camera.z * inv,
        ))
    }

    /// The camera-frame point seen at pixel `(u, v)` with optical-axis depth `depth_m`.
    pub fn unproject(&self, u: u32, v: u32, depth_m: f32) -> Vec3 {
        self.pixel_direction(u, v) * depth_m
    }
}

/// A pinhole camera with a pose: [`Intrinsics`] plus `world_from_camera` (a rigid transform,
/// camera frame x forward, y left, z up; see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Intrinsics.
    pub intrinsics: Intrinsics,
    /// Camera-to-world rigid transform.
    pub world_from_camera: Affine3A,
}

impl Camera {
    /// A camera from intrinsics and a pose.
    pub fn new(intrinsics: Intrinsics, world_from_camera: Affine3A) -> Self {
        Self {
            intrinsics,
            world_from_camera,
        }
    }

    /// A camera at `position` whose optical axis is `forward`, image-left is `left` and
    /// image-up is `up` (world frame; orthonormalised from `forward` and `up`).
    pub fn from_axes(
        intrinsics: Intrinsics,
        position: Vec3,
        forward: Vec3,
        up: Vec3,
    ) -> Result<Self, SensorError> {
        let x = forward.normalize_or_zero();
        let y = up.cross(x).normalize_or_zero();
        if x == Vec3::ZERO || y == Vec3::ZERO {
            return Err(SensorError::invalid(
                "camera.forward",
                format!("{forward} (up {up})"),
                "a non-zero forward direction not parallel to up",
            ));
        }
        let z = x.cross(y);
        Ok(Self::new(
            intrinsics,
            Affine3A::from_mat3_translation(Mat3::from_cols(x, y, z), position),
        ))
    }

    /// A camera at `eye` looking at `target`, image-up towards world +Z.
    pub fn look_at(intrinsics: Intrinsics, eye: Vec3, target: Vec3) -> Result<Self, SensorError> {
        Self::from_axes(intrinsics, eye, target - eye, Vec3::Z)
    }

    /// A camera at `position` with heading `yaw_rad` (counter-clockwise from world +X about +Z)
    /// and `pitch_rad` (positive looks up), no roll.
    pub fn from_yaw_pitch(
        intrinsics: Intrinsics,
        position: Vec3,
        yaw_rad: f32,
        pitch_rad: f32,
    ) -> Self {
        let r = Mat3::from_rotation_z(yaw_rad) * Mat3::from_rotation_y(-pitch_rad);
        Self::new(intrinsics, Affine3A::from_mat3_translation(r, position))
    }

    /// The Stretch head camera (D435 field of view, [`STRETCH_HEAD_HEIGHT_M`] above the floor at
    /// `floor_z`) at floor position `(x, y)` with the given yaw and pitch.
    pub fn stretch_head(
        intrinsics: Intrinsics,
        x: f32,
        y: f32,
        floor_z: f32,
        yaw_rad: f32,
        pitch_rad: f32,
    ) -> Self {
        Self::from_yaw_pitch(
            intrinsics,
            Vec3::new(x, y, floor_z + STRETCH_HEAD_HEIGHT_M),
            yaw_rad,
            pitch_rad,
        )
    }

    /// Camera position in the world.
    pub fn position(&self) -> Vec3 {
        self.world_from_camera.translation.into()
    }

    /// The world-frame optical axis (unit).
    pub fn forward(&self) -> Vec3 {
        self.world_from_camera.matrix3.x_axis.into()
    }

    /// The world-frame direction through pixel `(u, v)` with unit component along the optical
    /// axis (so the ray parameter of a hit is its depth).
    #[inline]
    pub fn pixel_direction(&self, u: u32, v: u32) -> Vec3 {
        self.world_from_camera
            .transform_vector3(self.intrinsics.pixel_direction(u, v))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn d435_fov_and_projection_roundtrip() {
        let i = Intrinsics::d435(848, 480);
        // Edge ray of the image makes half the FOV with the axis.
        let edge = Vec3::new(1.0, i.cx / i.fx, 0.0);
        assert!((edge.y.atan().to_degrees() * 2.0 - 87.0).abs() < 1e-3);
        let p = i.unproject(100, 200, 2.5);
        let uv = i.project(p).unwrap();
        assert!((uv - Vec2::new(100.5, 200.5)).length() < 1e-3);
        assert!(Intrinsics::new(0.0, 1.0, 0.0, 0.0, 1, 1).is_err());
        assert!(Intrinsics::new(1.0, 1.0, 0.0, 0.0, 0, 1).is_err());
    }

    #[test]
    fn conventions() {
        let i = Intrinsics::d435(64, 48);
        let c = Camera::from_yaw_pitch(i, Vec3::ZERO, std::f32::consts::FRAC_PI_2, 0.0);
        assert!((c.forward() - Vec3::Y).length() < 1e-6);
        let up = Camera::from_yaw_pitch(i, Vec3::ZERO, 0.0, 0.3);
        assert!(up.forward().z > 0.29);
        let la = Camera::look_at(i, Vec3::new(1.0, 1.0, 1.0), Vec3::new(1.0, 3.0, 1.0)).unwrap();
        assert!((la.forward() - Vec3::Y).length() < 1e-6);
        // Left image column looks to the camera's left (+Y for a camera along +X).
        let c0 = Camera::from_yaw_pitch(i, Vec3::ZERO, 0.0, 0.0);
        assert!(c0.pixel_direction(0, 24).y > 0.0);
        assert!(c0.pixel_direction(32, 0).z > 0.0);
        assert!(Camera::look_at(i, Vec3::ZERO, Vec3::Z).is_err());
    }
}
