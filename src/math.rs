//! Math types used across usanet.
//!
//! The world convention is **Z-up, right-handed, metres**; angles are radians. All types are
//! re-exported from the glam version that parry3d and rapier3d use, so values pass to the
//! physics crates without conversion.

pub use parry3d::glamx::glam::{Affine3A, Mat3, Mat4, Quat, Vec2, Vec3, Vec4};

/// The conversion from a Y-up frame (glTF, Habitat) to the usanet Z-up frame.
///
/// Maps `(x, y, z)` in a Y-up, -Z-forward frame to `(x, -z, y)`: Y-up becomes Z-up and the
/// handedness is preserved (it is a rotation of +90 degrees about X).
pub fn z_up_from_y_up() -> Mat4 {
    Mat4::from_cols(
        Vec4::new(1.0, 0.0, 0.0, 0.0),
        Vec4::new(0.0, 0.0, 1.0, 0.0),
        Vec4::new(0.0, -1.0, 0.0, 0.0),
        Vec4::new(0.0, 0.0, 0.0, 1.0),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn y_up_becomes_z_up_and_is_a_rotation() {
        let m = z_up_from_y_up();
        assert_eq!(m.transform_point3(Vec3::Y), Vec3::Z);
        assert_eq!(m.transform_point3(Vec3::NEG_Z), Vec3::Y);
        assert_eq!(m.transform_point3(Vec3::X), Vec3::X);
        assert!((m.determinant() - 1.0).abs() < 1e-6);
    }
}
