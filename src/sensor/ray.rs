//! Rays and first-hit records.

use crate::math::{Vec2, Vec3};

/// A ray `origin + t * direction`, `t` in `[0, t_max]`. The direction need not be unit length;
/// hit distances `t` are then in units of `direction`'s length.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Start point, world frame, metres.
    pub origin: Vec3,
    /// Direction, world frame (not necessarily normalised).
    pub direction: Vec3,
    /// Largest accepted `t` (`f32::INFINITY` for an unbounded ray).
    pub t_max: f32,
}

impl Ray {
    /// An unbounded ray.
    pub fn new(origin: Vec3, direction: Vec3) -> Self {
        Self {
            origin,
            direction,
            t_max: f32::INFINITY,
        }
    }

    /// Sets the largest accepted `t`.
    pub fn with_t_max(mut self, t_max: f32) -> Self {
        self.t_max = t_max;
        self
    }

    /// The point at parameter `t`.
    pub fn at(&self, t: f32) -> Vec3 {
        self.origin + t * self.direction
    }
}

/// The first surface a ray hits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayHit {
    /// Ray parameter of the hit (metres when the direction is unit length).
    pub t: f32,
    /// Global triangle index: triangles numbered over `scene.objects`, then their meshes, then
    /// the mesh's triangles, in order.
    pub triangle: u32,
    /// Index of the hit object in `scene.objects`.
    pub object: u32,
    /// Index of the hit mesh in that object's `meshes`.
    pub mesh: u32,
    /// Index of the hit triangle in that mesh's `triangles`.
    pub mesh_triangle: u32,
    /// The hit object's `instance_id` (>= 1).
    pub instance_id: u32,
    /// Barycentric coordinates `(u, v)`: the hit point is `(1-u-v) a + u b + v c` for the
    /// triangle's corners `[a, b, c]` as listed in the mesh.
    pub barycentric: Vec2,
}
