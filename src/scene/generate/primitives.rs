//! Closed triangle primitives (boxes, cylinders, spheres, tori) as [`Mesh`]es.
//!
//! Every primitive is a closed, outward-facing (counter-clockwise seen from outside) surface in
//! the frame it is built in (usanet: Z-up, metres). Flat faces get their own vertices so that
//! per-vertex normals computed from the triangles are exact face normals.

use std::f32::consts::TAU;

use crate::math::{Quat, Vec3};
use crate::scene::Mesh;

/// An axis-aligned box from `min` to `max` (24 vertices, 12 triangles).
pub fn cuboid(min: Vec3, max: Vec3) -> Mesh {
    let (a, b) = (min, max);
    // Each face: four corners counter-clockwise seen from outside.
    let faces: [[Vec3; 4]; 6] = [
        // -X
        [
            Vec3::new(a.x, a.y, a.z),
            Vec3::new(a.x, a.y, b.z),
            Vec3::new(a.x, b.y, b.z),
            Vec3::new(a.x, b.y, a.z),
        ],
        // +X
        [
            Vec3::new(b.x, a.y, a.z),
            Vec3::new(b.x, b.y, a.z),
            Vec3::new(b.x, b.y, b.z),
            Vec3::new(b.x, a.y, b.z),
        ],
        // -Y
        [
            Vec3::new(a.x, a.y, a.z),
            Vec3::new(b.x, a.y, a.z),
            Vec3::new(b.x, a.y, b.z),
            Vec3::new(a.x, a.y, b.z),
        ],
        // +Y
        [
            Vec3::new(a.x, b.y, a.z),
            Vec3::new(a.x, b.y, b.z),
            Vec3::new(b.x, b.y, b.z),
            Vec3::new(b.x, b.y, a.z),
        ],
        // -Z
        [
            Vec3::new(a.x, a.y, a.z),
            Vec3::new(a.x, b.y, a.z),
            Vec3::new(b.x, b.y, a.z),
            Vec3::new(b.x, a.y, a.z),
        ],
        // +Z
        [
            Vec3::new(a.x, a.y, b.z),
            Vec3::new(b.x, a.y, b.z),
            Vec3::new(b.x, b.y, b.z),
            Vec3::new(a.x, b.y, b.z),
        ],
    ];
    let mut positions = Vec::with_capacity(24);
    let mut triangles = Vec::with_capacity(12);
    for face in faces {
        let base = positions.len() as u32;
        positions.extend_from_slice(&face);
        triangles.push([base, base + 1, base + 2]);
        triangles.push([base, base + 2, base + 3]);
    }
    Mesh::new(positions, triangles)
}

/// A box of `size` centred at `center`.
pub fn box_centered(center: Vec3, size: Vec3) -> Mesh {
    cuboid(center - 0.5 * size, center + 0.5 * size)
}

/// A closed cylinder along +Z: bottom cap centred at `base`, `radius`, `height`, `segments`
/// sides (at least 3). Caps and side have separate vertices.
pub fn cylinder_z(base: Vec3, radius: f32, height: f32, segments: u32) -> Mesh {
    cylinder_between(base, base + Vec3::new(0.0, 0.0, height), radius, segments)
}

/// A closed cylinder whose axis runs from `a` to `b` (the cap centres), with `radius` and
/// `segments` sides (at least 3).
pub fn cylinder_between(a: Vec3, b: Vec3, radius: f32, segments: u32) -> Mesh {
    frustum_between(a, b, radius, radius, segments)
}

/// A closed truncated cone from `a` (radius `radius_a`) to `b` (radius `radius_b`); a radius
/// may be zero for a cone tip (that cap is then skipped).
pub fn frustum_between(a: Vec3, b: Vec3, radius_a: f32, radius_b: f32, segments: u32) -> Mesh {
    let n = segments.max(3);
    let axis = (b - a).normalize_or(Vec3::Z);
    let (u, v) = axis.any_orthonormal_pair();
    let ring = |center: Vec3, r: f32| -> Vec<Vec3> {
        (0..n)
            .map(|i| {
                let t = TAU * i as f32 / n as f32;
                center + r * (t.cos() * u + t.sin() * v)
            })
            .collect()
    };
    let bottom = ring(a, radius_a);
    let top = ring(b, radius_b);
    let mut positions: Vec<Vec3> = Vec::new();
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    // Side: (u, v, axis) is right-handed, so increasing angle is counter-clockwise around axis.
    let side = positions.len() as u32;
    positions.extend_from_slice(&bottom);
    positions.extend_from_slice(&top);
    for i in 0..n {
        let j = (i + 1) % n;
        let (b0, b1, t0, t1) = (side + i, side + j, side + n + i, side + n + j);
        if radius_b <= 0.0 {
            triangles.push([b0, b1, t0]);
        } else if radius_a <= 0.0 {
            triangles.push([b0, t1, t0]);
        } else {
            triangles.push([b0, b1, t1]);
            triangles.push([b0, t1, t0]);
        }
    }
    // Caps as fans around a centre vertex.
    if radius_a > 0.0 {
        let c = positions.len() as u32;
        positions.push(a);
        positions.extend_from_slice(&bottom);
        for i in 0..n {
            let j = (i + 1) % n;
            triangles.push([c, c + 1 + j, c + 1 + i]);
        }
    }
    if radius_b > 0.0 {
        let c = positions.len() as u32;
        positions.push(b);
        positions.extend_from_slice(&top);
        for i in 0..n {
            let j = (i + 1) % n;
            triangles.push([c, c + 1 + i, c + 1 + j]);
        }
    }
    Mesh::new(positions, triangles)
}

/// A UV sphere of `radius` at `center` with `segments` around and `rings` from pole to pole
/// (at least 3 and 2).
pub fn sphere(center: Vec3, radius: f32, segments: u32, rings: u32) -> Mesh {
    ellipsoid(center, Vec3::splat(radius), segments, rings)
}

/// An axis-aligned ellipsoid with semi-axes `radii` (a squashed sphere: cushions, foliage).
pub fn ellipsoid(center: Vec3, radii: Vec3, segments: u32, rings: u32) -> Mesh {
    let n = segments.max(3);
    let m = rings.max(2);
    let mut positions = vec![center + Vec3::new(0.0, 0.0, radii.z)];
    for r in 1..m {
        let phi = std::f32::consts::PI * r as f32 / m as f32;
        for i in 0..n {
            let t = TAU * i as f32 / n as f32;
            let dir = Vec3::new(phi.sin() * t.cos(), phi.sin() * t.sin(), phi.cos());
            positions.push(center + dir * radii);
        }
    }
    positions.push(center - Vec3::new(0.0, 0.0, radii.z));
    let south = positions.len() as u32 - 1;
    let ring = |r: u32, i: u32| 1 + (r - 1) * n + (i % n);
    let mut triangles = Vec::new();
    for i in 0..n {
        triangles.push([0, ring(1, i), ring(1, i + 1)]);
        triangles.push([south, ring(m - 1, i + 1), ring(m - 1, i)]);
    }
    for r in 1..m - 1 {
        for i in 0..n {
            let (a, b) = (ring(r, i), ring(r, i + 1));
            let (c, d) = (ring(r + 1, i), ring(r + 1, i + 1));
            triangles.push([a, c, d]);
            triangles.push([a, d, b]);
        }
    }
    Mesh::new(positions, triangles)
}

/// A torus (ring) centred at `center`, in the plane normal to `axis`, with `major_radius`
/// (centre to tube centre) and `minor_radius` (tube), `segments` around the ring and `sides`
/// around the tube.
pub fn torus(
    center: Vec3,
    axis: Vec3,
    major_radius: f32,
    minor_radius: f32,
    segments: u32,
    sides: u32,
) -> Mesh {
    let n = segments.max(3);
    let s = sides.max(3);
    let w = axis.normalize_or(Vec3::Z);
    let (u, v) = w.any_orthonormal_pair();
    let mut positions = Vec::with_capacity((n * s) as usize);
    for i in 0..n {
        let t = TAU * i as f32 / n as f32;
        let radial = t.cos() * u + t.sin() * v;
        for k in 0..s {
            let p = TAU * k as f32 / s as f32;
            positions.push(
                center
                    + (major_radius + minor_radius * p.cos()) * radial
                    + minor_radius * p.sin() * w,
            );
        }
    }
    let idx = |i: u32, k: u32| (i % n) * s + (k % s);
    let mut triangles = Vec::with_capacity((2 * n * s) as usize);
    for i in 0..n {
        for k in 0..s {
            let (a, b, c, d) = (idx(i, k), idx(i + 1, k), idx(i + 1, k + 1), idx(i, k + 1));
            triangles.push([a, b, c]);
            triangles.push([a, c, d]);
        }
    }
    Mesh::new(positions, triangles)
}

/// Appends `other`'s vertices and triangles to `mesh` (materials are not touched).
pub fn append(mesh: &mut Mesh, other: &Mesh) {
    let base = mesh.positions.len() as u32;
    mesh.positions.extend_from_slice(&other.positions);
    mesh.triangles.extend(
        other
            .triangles
            .iter()
            .map(|t| [t[0] + base, t[1] + base, t[2] + base]),
    );
}

/// Rotates `mesh` about the vertical axis through `pivot` by `yaw` radians (counter-clockwise
/// seen from above).
pub fn rotate_z(mesh: &mut Mesh, pivot: Vec3, yaw: f32) {
    let q = Quat::from_rotation_z(yaw);
    for p in &mut mesh.positions {
        *p = pivot + q * (*p - pivot);
    }
}

/// Moves every vertex of `mesh` by `offset`.
pub fn translate(mesh: &mut Mesh, offset: Vec3) {
    for p in &mut mesh.positions {
        *p += offset;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Signed volume by the divergence theorem: positive for an outward-facing closed mesh.
    fn volume(m: &Mesh) -> f32 {
        (0..m.triangles.len())
            .map(|i| {
                let [a, b, c] = m.triangle(i);
                a.dot(b.cross(c)) / 6.0
            })
            .sum()
    }

    #[test]
    fn cuboid_is_closed_with_exact_volume() {
        let m = cuboid(Vec3::new(-1.0, 0.0, 2.0), Vec3::new(1.0, 0.5, 3.0));
        assert!(m.is_closed());
        assert_eq!(m.triangles.len(), 12);
        assert!((volume(&m) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn cylinder_is_closed_and_volume_approaches_pi_r2_h() {
        let m = cylinder_z(Vec3::new(1.0, 2.0, 0.0), 0.5, 2.0, 64);
        assert!(m.is_closed());
        // A 64-gon has area n/2 r^2 sin(2pi/n).
        let expected = 32.0 * 0.25 * (TAU / 64.0).sin() * 2.0;
        assert!((volume(&m) - expected).abs() < 1e-4, "{}", volume(&m));
        let (lo, hi) = m.bounds().unwrap();
        assert!((lo.z - 0.0).abs() < 1e-6 && (hi.z - 2.0).abs() < 1e-6);
    }

    #[test]
    fn tilted_cylinder_and_cone_are_closed_and_outward() {
        let m = cylinder_between(Vec3::ZERO, Vec3::new(1.0, 1.0, 0.3), 0.1, 8);
        assert!(m.is_closed());
        assert!(volume(&m) > 0.0);
        let c = frustum_between(Vec3::ZERO, Vec3::Z, 0.5, 0.0, 12);
        assert!(c.is_closed());
        // Cone volume of a 12-gon base: A h / 3.
        let base = 6.0 * 0.25 * (TAU / 12.0).sin();
        assert!((volume(&c) - base / 3.0).abs() < 1e-5);
    }

    #[test]
    fn sphere_and_torus_are_closed_and_outward() {
        let s = sphere(Vec3::new(0.0, 0.0, 1.0), 1.0, 32, 16);
        assert!(s.is_closed());
        let v = volume(&s);
        assert!((v - 4.0 / 3.0 * std::f32::consts::PI).abs() < 0.15, "{v}");
        let t = torus(Vec3::ZERO, Vec3::X, 1.0, 0.2, 48, 16);
        assert!(t.is_closed());
        let expected = 2.0 * std::f32::consts::PI.powi(2) * 1.0 * 0.04;
        assert!((volume(&t) - expected).abs() / expected < 0.03);
    }

    #[test]
    fn rotate_quarter_turn_maps_x_to_y() {
        let mut m = cuboid(Vec3::new(0.0, -0.1, 0.0), Vec3::new(1.0, 0.1, 0.1));
        rotate_z(&mut m, Vec3::ZERO, std::f32::consts::FRAC_PI_2);
        let (lo, hi) = m.bounds().unwrap();
        assert!((hi.y - 1.0).abs() < 1e-6 && (lo.x + 0.1).abs() < 1e-6);
    }
}
