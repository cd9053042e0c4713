//! Input encodings of 3-D points.

use burn::tensor::Tensor;

use crate::math::Vec3;

/// NeRF positional encoding `[x, sin(2^k x), cos(2^k x)]`, `k = 0..frequencies`, of raw
/// coordinates (no pi factor), as in the USA-Net implementation.
///
/// # Shapes
/// - output: row-major `[points.len(), 3 + 6 * frequencies]`; per row `x, y, z`, then for each
///   `k`: `sin(2^k x), sin(2^k y), sin(2^k z), cos(2^k x), cos(2^k y), cos(2^k z)`.
pub fn encode_positional(points: &[Vec3], frequencies: usize) -> Vec<f32> {
    let width = 3 + 6 * frequencies;
    let mut out = Vec::with_capacity(points.len() * width);
    for p in points {
        let c = [p.x, p.y, p.z];
        out.extend_from_slice(&c);
        for k in 0..frequencies {
            let s = (1u64 << k) as f32;
            out.extend(c.iter().map(|v| (v * s).sin()));
            out.extend(c.iter().map(|v| (v * s).cos()));
        }
    }
    out
}

/// [`encode_positional`] as tensor operations, so that gradients flow back to the points.
///
/// # Shapes
/// - `points`: `[n, 3]`
/// - output: `[n, 3 + 6 * frequencies]`, the same column order as [`encode_positional`].
pub fn encode_positional_tensor(points: Tensor<2>, frequencies: usize) -> Tensor<2> {
    let mut parts = Vec::with_capacity(1 + 2 * frequencies);
    parts.push(points.clone());
    for k in 0..frequencies {
        let scaled = points.clone().mul_scalar((1u64 << k) as f32);
        parts.push(scaled.clone().sin());
        parts.push(scaled.cos());
    }
    Tensor::cat(parts, 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_values() {
        let e = encode_positional(&[Vec3::new(0.5, 0.0, -1.0)], 2);
        assert_eq!(e.len(), 15);
        assert_eq!(&e[0..3], &[0.5, 0.0, -1.0]);
        assert!((e[3] - 0.5f32.sin()).abs() < 1e-7);
        assert!((e[8] - (-1.0f32).cos()).abs() < 1e-7);
        assert!((e[9] - 1.0f32.sin()).abs() < 1e-7);
        assert!((e[14] - (-2.0f32).cos()).abs() < 1e-7);
    }
}
