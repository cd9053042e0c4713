//! Triangle meshes with their material, in world coordinates.

use std::sync::Arc;

use crate::math::{Mat4, Vec2, Vec3, Vec4};

/// An RGBA8 texture image, rows top to bottom (glTF convention: UV (0,0) is the top-left corner).
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height * 4` bytes, row-major, sRGB-encoded RGBA.
    pub rgba8: Vec<u8>,
}

impl Texture {
    /// Bilinear sample with repeat wrapping, returned as linear-ish RGBA in `[0, 1]`
    /// (the sRGB bytes divided by 255; usanet shades in that space).
    pub fn sample_bilinear(&self, uv: Vec2) -> Vec4 {
        if self.width == 0 || self.height == 0 {
            return Vec4::ONE;
        }
        let x = uv.x * self.width as f32 - 0.5;
        let y = uv.y * self.height as f32 - 0.5;
        let x0 = x.floor();
        let y0 = y.floor();
        let fx = x - x0;
        let fy = y - y0;
        let texel = |ix: f32, iy: f32| -> Vec4 {
            let w = self.width as i64;
            let h = self.height as i64;
            let px = (ix as i64).rem_euclid(w) as usize;
            let py = (iy as i64).rem_euclid(h) as usize;
            let i = (py * self.width as usize + px) * 4;
            Vec4::new(
                f32::from(self.rgba8[i]),
                f32::from(self.rgba8[i + 1]),
                f32::from(self.rgba8[i + 2]),
                f32::from(self.rgba8[i + 3]),
            ) / 255.0
        };
        let top = texel(x0, y0).lerp(texel(x0 + 1.0, y0), fx);
        let bottom = texel(x0, y0 + 1.0).lerp(texel(x0 + 1.0, y0 + 1.0), fx);
        top.lerp(bottom, fy)
    }
}

/// The surface appearance of a mesh (glTF metallic-roughness, base colour only).
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// Base colour factor, linear RGBA in `[0, 1]`; multiplies vertex colours and the texture.
    pub base_color: Vec4,
    /// Optional base-colour texture, sampled with the mesh's `uvs`.
    pub base_color_texture: Option<Arc<Texture>>,
}

impl Default for Material {
    fn default() -> Self {
        Self {
            base_color: Vec4::ONE,
            base_color_texture: None,
        }
    }
}

impl Material {
    /// A plain material of one colour (RGB in `[0, 1]`, opaque).
    pub fn from_rgb(r: f32, g: f32, b: f32) -> Self {
        Self {
            base_color: Vec4::new(r, g, b, 1.0),
            base_color_texture: None,
        }
    }
}

/// An indexed triangle mesh with one material, vertices in world coordinates (Z-up, metres).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Mesh {
    /// Vertex positions, world frame, metres.
    pub positions: Vec<Vec3>,
    /// Triangles as indices into `positions`, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
    /// Optional per-vertex texture coordinates (same length as `positions`).
    pub uvs: Option<Vec<Vec2>>,
    /// Optional per-vertex linear RGBA colours (same length as `positions`).
    pub colors: Option<Vec<Vec4>>,
    /// The material of every triangle of this mesh.
    pub material: Material,
}

impl Mesh {
    /// A mesh from positions and triangles with a default (white) material.
    pub fn new(positions: Vec<Vec3>, triangles: Vec<[u32; 3]>) -> Self {
        Self {
            positions,
            triangles,
            ..Self::default()
        }
    }

    /// Sets the material.
    pub fn with_material(mut self, material: Material) -> Self {
        self.material = material;
        self
    }

    /// Applies `transform` to every position in place.
    pub fn transform(&mut self, transform: &Mat4) {
        for p in &mut self.positions {
            *p = transform.transform_point3(*p);
        }
        if transform.determinant() < 0.0 {
            // A mirroring transform flips the winding; restore counter-clockwise order.
            for t in &mut self.triangles {
                t.swap(1, 2);
            }
        }
    }

    /// The three corners of triangle `i`.
    pub fn triangle(&self, i: usize) -> [Vec3; 3] {
        let [a, b, c] = self.triangles[i];
        [
            self.positions[a as usize],
            self.positions[b as usize],
            self.positions[c as usize],
        ]
    }

    /// The triangles facing up (normal within ~25 degrees of +Z, degenerate ones skipped)
    /// with their areas, m²: the floor and other surfaces one could stand things on.
    pub(crate) fn upward_triangles(&self) -> impl Iterator<Item = ([Vec3; 3], f32)> + '_ {
        (0..self.triangles.len()).filter_map(|i| {
            let [a, b, c] = self.triangle(i);
            let n = (b - a).cross(c - a);
            let len = n.length();
            (!len.is_nan() && len > 0.0 && n.z / len >= 0.9).then_some(([a, b, c], 0.5 * len))
        })
    }

    /// Axis-aligned bounds `(min, max)` of the referenced vertices, or `None` when empty.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let mut it = self.positions.iter();
        let first = *it.next()?;
        Some(it.fold((first, first), |(lo, hi), p| (lo.min(*p), hi.max(*p))))
    }

    /// Whether every edge is shared by exactly two triangles with opposite orientation
    /// (a closed, consistently oriented surface, so inside/outside is defined).
    pub fn is_closed(&self) -> bool {
        use std::collections::HashMap;
        if self.triangles.is_empty() {
            return false;
        }
        // Weld vertices by exact position so that split normals/UVs do not open the surface.
        let mut weld: HashMap<[u32; 3], u32> = HashMap::new();
        let ids: Vec<u32> = self
            .positions
            .iter()
            .map(|p| {
                let key = [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()];
                let next = weld.len() as u32;
                *weld.entry(key).or_insert(next)
            })
            .collect();
        let mut edges: HashMap<(u32, u32), i32> = HashMap::new();
        for t in &self.triangles {
            let v = [ids[t[0] as usize], ids[t[1] as usize], ids[t[2] as usize]];
            for k in 0..3 {
                let (a, b) = (v[k], v[(k + 1) % 3]);
                if a == b {
                    continue;
                }
                *edges.entry((a, b)).or_insert(0) += 1;
            }
        }
        edges
            .iter()
            .all(|(&(a, b), &n)| n == 1 && edges.get(&(b, a)) == Some(&1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tetrahedron() -> Mesh {
        Mesh::new(
            vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z],
            vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
        )
    }

    #[test]
    fn closed_detection() {
        let mut m = tetrahedron();
        assert!(m.is_closed());
        m.triangles.pop();
        assert!(!m.is_closed());
    }

    #[test]
    fn mirroring_transform_keeps_closed_orientation() {
        let mut m = tetrahedron();
        m.transform(&Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0)));
        assert!(m.is_closed());
        assert_eq!(
            m.bounds(),
            Some((Vec3::new(-1.0, 0.0, 0.0), Vec3::new(0.0, 1.0, 1.0)))
        );
    }

    #[test]
    fn bilinear_texture_sample() {
        let tex = Texture {
            width: 2,
            height: 1,
            rgba8: vec![0, 0, 0, 255, 255, 255, 255, 255],
        };
        let mid = tex.sample_bilinear(Vec2::new(0.5, 0.5));
        assert!((mid.x - 0.5).abs() < 1e-6);
        let left = tex.sample_bilinear(Vec2::new(0.25, 0.5));
        assert!(left.x.abs() < 1e-6);
    }
}
