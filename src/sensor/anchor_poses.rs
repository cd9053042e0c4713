//! Camera poses of the peer ray-casting benchmark (`../shared/anchors/scene.json`).
//!
//! The anchor's pinhole model: `fx = fy = W/2`, `cx = W/2`, `cy = H/2`, one ray per pixel centre,
//! `ray(u, v) = forward + ((u+0.5-cx)/fx) right - ((v+0.5-cy)/fy) up` (un-normalised, so the hit
//! parameter is planar depth). Poses are in the glTF file's Y-up frame; [`AnchorPose::camera`]
//! maps them through a world transform (such as [`crate::math::z_up_from_y_up`]) to a usanet
//! [`Camera`] that casts exactly the same rays.

use std::path::Path;

use serde::Deserialize;

use crate::math::{Mat4, Vec3};

use super::camera::{Camera, Intrinsics};
use super::error::SensorError;

/// One anchor camera pose (file frame).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
pub struct AnchorPose {
    /// Camera centre.
    pub position: [f32; 3],
    /// Optical axis (unit).
    pub forward: [f32; 3],
    /// Image right (unit).
    pub right: [f32; 3],
    /// Image up (unit).
    pub up: [f32; 3],
}

#[derive(Deserialize)]
struct CameraBlock {
    poses: Vec<AnchorPose>,
}

#[derive(Deserialize)]
struct SceneJson {
    camera: CameraBlock,
}

impl AnchorPose {
    /// Reads `camera.poses` from an anchor `scene.json`.
    pub fn load_all(path: &Path) -> Result<Vec<Self>, SensorError> {
        let text = std::fs::read_to_string(path).map_err(|source| SensorError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let json: SceneJson = serde_json::from_str(&text).map_err(|e| SensorError::Format {
            path: path.to_path_buf(),
            message: format!("expected an anchor scene.json with camera.poses: {e}"),
        })?;
        if json.camera.poses.is_empty() {
            return Err(SensorError::Format {
                path: path.to_path_buf(),
                message: "camera.poses is empty".into(),
            });
        }
        Ok(json.camera.poses)
    }

    /// The anchor intrinsics for a `width x height` image (`fx = fy = W/2`, centred).
    pub fn intrinsics(width: u32, height: u32) -> Result<Intrinsics, SensorError> {
        let w = width as f32;
        Intrinsics::new(
            0.5 * w,
            0.5 * w,
            0.5 * w,
            0.5 * height as f32,
            width,
            height,
        )
    }

    /// The usanet camera casting the anchor's rays, with the pose mapped by
    /// `world_from_file` (a rotation, e.g. Y-up to Z-up).
    pub fn camera(
        &self,
        intrinsics: Intrinsics,
        world_from_file: &Mat4,
    ) -> Result<Camera, SensorError> {
        let p = world_from_file.transform_point3(Vec3::from(self.position));
        let f = world_from_file.transform_vector3(Vec3::from(self.forward));
        let u = world_from_file.transform_vector3(Vec3::from(self.up));
        Camera::from_axes(intrinsics, p, f, u)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn anchor_rays_are_reproduced() {
        let pose = AnchorPose {
            position: [6.3, 1.3, 4.6],
            forward: [-0.992695, 0.0, -0.12065],
            right: [0.12065, 0.0, -0.992695],
            up: [0.0, 1.0, 0.0],
        };
        let m = crate::math::z_up_from_y_up();
        let intr = AnchorPose::intrinsics(160, 120).unwrap();
        let cam = pose.camera(intr, &m).unwrap();
        for (u, v) in [(0u32, 0u32), (37, 91), (159, 119)] {
            let a = (u as f32 + 0.5 - 80.0) / 80.0;
            let b = (v as f32 + 0.5 - 60.0) / 80.0;
            let want =
                Vec3::from(pose.forward) + a * Vec3::from(pose.right) - b * Vec3::from(pose.up);
            let want = m.transform_vector3(want);
            assert!((cam.pixel_direction(u, v) - want).length() < 1e-5);
        }
        assert!((cam.position() - m.transform_point3(Vec3::from(pose.position))).length() < 1e-6);
    }
}
